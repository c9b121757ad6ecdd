#pragma once
/// `calibrated.urdf` (CONTRACT.md §6, 1.1): the input URDF with every
/// estimated joint offset folded into that joint's `<origin>`, so that its FK
/// with the controller's raw readings is the calibrated model's.
///
/// A joint offset delta_i of joint i (true angle = reading + delta, CONTRACT
/// §1) turns that joint's origin about its own axis: origin' = origin *
/// Rot(axis, delta_i). The translation and the axis stay as they are (the
/// axis is invariant under that turn); only the `rpy` attribute of that
/// joint's `<origin>` element is rewritten (17 significant digits), or an
/// `<origin rpy="..."/>` element added where the joint has none. Every other
/// byte of the file is kept, including comments, meshes and the joints whose
/// offset is exactly 0 (held fixed or not estimated).

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/kinematics/robot_model.hpp"

namespace pointcal::datasets {

/// The edited text. `robot` is the model read from `urdf_text` (its joint
/// names and axes), `offsets_rad` one delta per joint. `file` names the text
/// in errors. Throws FileError when a joint of the model is not found in the
/// text, or an `<origin>` cannot be read (malformed xyz/rpy), and
/// std::invalid_argument when the sizes differ or an offset is not finite.
std::string calibrated_urdf_text(const std::string& urdf_text, const std::string& file,
                                 const kinematics::RobotModel& robot, const Eigen::VectorXd& offsets_rad);

/// calibrated_urdf_text of the file the model was read from (robot.urdf->file).
/// Throws std::invalid_argument when the model was not read from a URDF,
/// FileError when the file cannot be read.
std::string calibrated_urdf_of(const kinematics::RobotModel& robot, const Eigen::VectorXd& offsets_rad);

/// The whole-model form (`--model full`, contact data): joint i's origin
/// becomes origin * E_i * Rot(axis, delta_i) (E_i = origin_corrections[i],
/// translation in mm, written in metres; both xyz and rpy rewritten where
/// they change; empty: no corrections), and with `tool_point_tip_mm` the
/// fixed joint into the tip link moves by it (origin * Trans(c)), so that
/// the tip link sits at the ball centre; when a moving joint carries the
/// tip link (no fixed origin to fold into) a fixed joint and a new link
/// ball_link_name(robot) at c are added instead.
std::string calibrated_urdf_text(const std::string& urdf_text, const std::string& file,
                                 const kinematics::RobotModel& robot, const Eigen::VectorXd& offsets_rad,
                                 const std::vector<Eigen::Isometry3d>& origin_corrections,
                                 const std::optional<Eigen::Vector3d>& tool_point_tip_mm);
std::string calibrated_urdf_of(const kinematics::RobotModel& robot, const Eigen::VectorXd& offsets_rad,
                               const std::vector<Eigen::Isometry3d>& origin_corrections,
                               const std::optional<Eigen::Vector3d>& tool_point_tip_mm);

/// The link added for the ball centre when a moving joint carries the tip
/// link: `<tip_link>_ball`.
std::string ball_link_name(const kinematics::RobotModel& robot);

}  // namespace pointcal::datasets
