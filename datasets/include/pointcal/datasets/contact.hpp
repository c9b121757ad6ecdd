#pragma once
/// The contact (ball-in-socket) part of a dataset (CONTRACT.md §5b, 1.1): a
/// ball on the tool sits in fixed sockets whose positions are unknown; a
/// record is the joint reading of one posture with the ball in one socket.
/// Lengths in mm; the tool point is in the robot's tip frame (the `flange`
/// of its model).

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <yaml-cpp/yaml.h>

#include "pointcal/datasets/yaml_node.hpp"

namespace pointcal::datasets {

/// One socket; `group` names the placement of the socket block it belongs to.
struct ContactSocket {
  std::string id;
  std::string group;
};

/// A known distance between two sockets (centre to centre), mm.
struct SocketDistance {
  std::string socket_a;
  std::string socket_b;
  double distance_mm = 0.0;
};

/// The `contact:` section.
struct ContactSetup {
  Eigen::Vector3d tool_point_tip_mm = Eigen::Vector3d::Zero();  ///< nominal ball centre, tip frame
  /// 1-sigma prior of the ball centre per axis about `tool_point_tip_mm`;
  /// absent: the ball centre is exact (not estimated).
  std::optional<double> tool_tolerance_mm;
  std::vector<ContactSocket> sockets;
  std::vector<SocketDistance> distances;
  /// `noise.contact_mm` of the dataset (§5b): the ball's play in a socket,
  /// 1-sigma per axis, mm; absent when the file has none. Kept here, not in
  /// records::HardwareNoise, which describes the PSD hardware.
  std::optional<double> contact_noise_mm;

  /// Index of the socket `id` in `sockets`, -1 when absent.
  int socket_index(const std::string& id) const;
};

/// Reads `contact:` (the section's own node): tool_point 3 finite values,
/// tool_tolerance_mm optional > 0, sockets a non-empty list of {id, group}
/// with unique non-empty ids, distances optional {between: [a, b], mm > 0}
/// naming two different declared sockets. Throws FileError naming file and key path.
ContactSetup read_contact(const YamlNode& node);

/// Checks what read_contact checks on a section built in memory; `file` names
/// it in the FileError.
void validate_contact(const ContactSetup& contact, const std::string& file);

/// `noise:` of a contact dataset: {joint_rad, contact_mm}, both optional,
/// finite and >= 0; joint_rad goes to `joint_rad` (left as is when absent),
/// contact_mm to `contact.contact_noise_mm`.
void read_contact_noise(const YamlNode& node, double& joint_rad, ContactSetup& contact);

/// Emits the value of `noise:` of a contact dataset: {joint_rad when given, contact_mm when set}.
void emit_contact_noise(YAML::Emitter& out, std::optional<double> joint_rad, const ContactSetup& contact);

/// Emits the value of `contact:` (the caller writes the key).
void emit(YAML::Emitter& out, const ContactSetup& contact);

}  // namespace pointcal::datasets
