#pragma once
/// Readers and writers of the contract's sections (CONTRACT.md §1–§5): each
/// reader takes the section's own node (the value under `robot:` etc.),
/// validates everything and throws FileError naming file and key path; each
/// emitter writes the value (the caller writes the key) with doubles in
/// their shortest round-trip form, so write -> read gives the same doubles.
/// Units: mm and rad, as in the files.

#include <Eigen/Geometry>
#include <yaml-cpp/yaml.h>

#include "pointcal/datasets/yaml_node.hpp"
#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/kinematics/laser_beam.hpp"
#include "pointcal/kinematics/robot_model.hpp"
#include "pointcal/records/record.hpp"
#include "pointcal/vision/camera_model.hpp"

namespace pointcal::datasets {

/// `{translation: [x, y, z], quat_wxyz: [w, x, y, z]}` -> T_a_b. A quaternion
/// whose norm differs from 1 by more than 1e-6 is an error; within that it is
/// normalised so the rotation is orthonormal.
Eigen::Isometry3d read_transform(const YamlNode& node);
/// §2. convention dh|mdh; joints {d, a, alpha, theta_offset, min, max} all
/// required; T_base_link0 / T_linkN_flange optional (identity).
/// §2b. Or {urdf: FILE, base_link (optional: the root), tip_link, name
/// (optional)}: FILE relative to the file holding the section, read by
/// read_urdf_robot (urdf_robot.hpp); its errors name the section's key and the URDF.
kinematics::RobotModel read_robot(const YamlNode& node);
/// §3. direction must be a unit vector within 1e-6 (kept as written);
/// tolerance optional {position_mm, angle_rad}, both >= 0.
kinematics::LaserBeam read_laser(const YamlNode& node);
/// The laser's `colour` (docs/COLOUR.md): a wavelength in nm from 380 to 780,
/// or red (650), orange (605), yellow (589), green (532), blue (450) or
/// violet (405); anything else is a FileError naming the node. Returns nm.
double read_laser_colour(const YamlNode& node);
/// §3. width, height > 0; fx, fy > 0; distortion optional (zeros), 5 values;
/// T_flange_camera optional (identity). Also the forms of camera_forms.hpp
/// (ROS / OpenCV keys inline, or `file:` naming another tool's file).
vision::CameraModel read_camera(const YamlNode& node);
/// §4. PSD ids unique, tag ids unique, family tag36h11, target ids unique,
/// every chain non-empty and naming declared PSDs; tags optional.
kinematics::Fixture read_fixture(const YamlNode& node);
/// §5 `noise:` {joint_rad, psd_mm}, both finite and >= 0.
records::HardwareNoise read_noise(const YamlNode& node);

/// Emit a double as yaml_double() writes it (yaml_scalars.hpp); non-finite -> std::invalid_argument.
void emit_double(YAML::Emitter& out, double value);
/// Emit a string, quoted only when a plain scalar would read back differently (yaml_string_needs_quotes).
void emit_string(YAML::Emitter& out, const std::string& value);
/// Emit a flow sequence of doubles.
void emit_doubles(YAML::Emitter& out, const Eigen::VectorXd& values);

void emit(YAML::Emitter& out, const Eigen::Isometry3d& T_a_b);  ///< w >= 0
/// A model read from a URDF (robot.urdf set) is written in the URDF form, its
/// file as the absolute path it was read from; any other as its DH/MDH table
/// (a general chain without a URDF as its standard DH, kinematics::to_standard_dh).
void emit(YAML::Emitter& out, const kinematics::RobotModel& robot);
void emit(YAML::Emitter& out, const kinematics::LaserBeam& laser);
void emit(YAML::Emitter& out, const vision::CameraModel& camera);
void emit(YAML::Emitter& out, const kinematics::Fixture& fixture);
void emit(YAML::Emitter& out, const records::HardwareNoise& noise);

}  // namespace pointcal::datasets
