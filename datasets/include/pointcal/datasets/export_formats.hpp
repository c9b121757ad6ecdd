#pragma once
/// The files `pointcal export` writes for the robot's controller and for
/// scripts (docs/EXPORT.md). Every one states pointcal's sign convention
/// (CONTRACT.md §1): the true joint angle is the controller's reading plus
/// the offset delta.

#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/datasets/result_file.hpp"
#include "pointcal/kinematics/robot_model.hpp"

namespace pointcal::datasets {

/// Throws std::invalid_argument when the result's joint count (offsets,
/// sigmas, identifiable) is not the robot's: the result is of another robot.
void check_result_of_robot(const ResultFile& result, const kinematics::RobotModel& robot);

/// The plain table as YAML (`format: pointcal-offsets`): per joint its
/// offset (rad and degrees), 1-sigma (null where not estimated) and whether
/// the data determined it. Throws std::invalid_argument when the result's
/// joint count is not the robot's.
std::string offsets_table_yaml(const ResultFile& result, const kinematics::RobotModel& robot);

/// The same table as CSV: one comment line (`# ...`, the sign convention),
/// a header `joint,name,offset_rad,sigma_rad,offset_deg,sigma_deg,identifiable`,
/// one row per joint; an empty sigma where not estimated.
std::string offsets_table_csv(const ResultFile& result, const kinematics::RobotModel& robot);

/// A URDF of the calibrated chain (for a robot given as a DH or MDH table, or
/// any model): links `base`, `link_1` ... `link_N`, `flange`; joint i
/// (named as in the model, else `joint_i`) revolute about its z axis with the
/// origin O_i of kinematics::z_axis_chain (offsets folded in) for a DH or MDH
/// table; a general chain (URDF, or a `--model full` calibration) keeps its
/// own origins and axes (offsets folded in, exact); limits from
/// the model, effort and velocity 0 (pointcal knows no dynamics); a fixed
/// joint `flange_fixed` to `flange`. Metres, 17 significant digits: its FK
/// with the raw readings is the calibrated model's.
std::string chain_urdf(const kinematics::RobotModel& robot, const Eigen::VectorXd& offsets_rad);

/// Which of ur_description's frames pointcal's `base` is.
enum class UrBaseFrame {
  base,       ///< the controller's Base frame (`base`, = `base_link_inertia`): UR's DH tables
  base_link,  ///< ROS's `base_link` (REP-103, turned by pi about z from `base`)
};

/// The kinematics calibration file Universal Robots' ROS driver and
/// ur_description read (`kinematics:` with shoulder, upper_arm, forearm,
/// wrist_1, wrist_2, wrist_3, each x y z (m) roll pitch yaw (rad), and
/// `hash`): ur_description builds base_link -> (Rz(pi)) base_link_inertia ->
/// per joint Trans(x,y,z) Rz(yaw)Ry(pitch)Rx(roll) Rz(q_i) -> wrist_3_link ->
/// flange -> tool0 from it. pointcal's flange must be UR's `tool0` (up to a
/// turn about and a shift along the last axis, which the last joint's origin
/// takes). Throws std::invalid_argument naming what does not fit: not 6
/// joints, or a flange off the last axis or tilted against tool0.
std::string ur_kinematics_yaml(const kinematics::RobotModel& robot, const Eigen::VectorXd& offsets_rad,
                               UrBaseFrame base_frame);

/// The fixed transform wrist_3_link -> tool0 of ur_description (flange, then tool0).
Eigen::Isometry3d ur_wrist3_to_tool0();

/// A short text for the technician of an ABB controller: per axis the
/// offset in degrees (arm side) and its 1-sigma, which axes not to touch
/// (not determined by the data: the base rotation, a free laser mount), and
/// how to turn the arm-side offset into the controller's motor-side
/// calibration offset, with the check to make afterwards. `source` names the
/// result in the text.
std::string abb_offsets_text(const ResultFile& result, const kinematics::RobotModel& robot, const std::string& source);

}  // namespace pointcal::datasets
