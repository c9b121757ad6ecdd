#pragma once
/// `pointcal import-contacts`: ball-in-socket recordings kept as per-socket
/// CSV files of joint readings (MUKCa's layout) to a contact dataset
/// (CONTRACT.md §5b, 1.1).
///
/// Layout: FOLDER/<placement>/hole_<k>.csv, one folder per placement of the
/// socket block, one file per socket k (k a non-negative integer); each
/// non-empty line of a file is one posture: N comma-separated joint readings
/// in rad (N the robot's joint count). Lines starting with '#' are comments.

#include <filesystem>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "pointcal/datasets/dataset.hpp"

namespace pointcal::datasets {

struct ContactImportOptions {
  Eigen::Vector3d tool_point_tip_mm = Eigen::Vector3d::Zero();  ///< nominal ball centre, tip frame
  std::optional<double> tool_tolerance_mm;    ///< 1-sigma prior; absent: exact
  /// Distance between consecutive sockets (k, k+1 in the sorted order) of a
  /// placement, mm; absent: no distances.
  std::optional<double> socket_distance_mm;
  std::optional<double> joint_noise_rad;   ///< noise.joint_rad to write (absent: no noise block)
  std::optional<double> contact_noise_mm;  ///< noise.contact_mm to write
};

/// Reads every FOLDER/<placement>/hole_<k>.csv (placements and sockets sorted
/// by name and k) into a validated contact dataset: sockets "<placement>.<k>"
/// in group "<placement>", records numbered from 0 in that order. Throws
/// FileError naming the file and "line L" for an unreadable file or a
/// malformed row (wrong count, not a finite number), and naming FOLDER when
/// it holds no placement with a hole_<k>.csv.
Dataset import_contact_folder(const std::filesystem::path& folder, const kinematics::RobotModel& robot,
                              const ContactImportOptions& options);

/// One CSV file: its rows of `joint_count` readings (same errors as above).
std::vector<Eigen::VectorXd> read_joint_csv(const std::filesystem::path& file, int joint_count);

}  // namespace pointcal::datasets
