#pragma once
/// Analytic derivatives of the flange pose.

#include <vector>

#include <Eigen/Core>

#include "pointcal/kinematics/robot_model.hpp"

namespace pointcal::kinematics {

using Matrix6X = Eigen::Matrix<double, 6, Eigen::Dynamic>;

/// The geometric Jacobian of the flange at `joints` = q + delta, in the base
/// frame: column i = [z_i x (p_flange - o_i); z_i] with z_i joint i's unit axis
/// (DH: a link z axis; general chain: its own axis) and o_i a point on it, rows 0-2 the velocity of
/// the flange origin (mm/rad), rows 3-5 its angular velocity (rad/rad).
/// Because theta_i = q_i + theta_offset_i + delta_i it is at once the
/// derivative with respect to the readings q and to the offsets delta.
Matrix6X geometric_jacobian(const RobotModel& model, const Eigen::VectorXd& joints);

/// The same from the link frames at those joints (link_frames), into `J`
/// (resized to 6 x N): no forward kinematics of its own, for a caller that
/// has the frames already.
void geometric_jacobian(const RobotModel& model, const std::vector<Eigen::Isometry3d>& frames, Matrix6X& J);

/// d T_base_flange / d delta_i (= d / d q_i) as 4x4 matrices, one per joint:
/// hat(xi_i) * T_base_flange with xi_i the joint's unit twist in the base frame.
std::vector<Eigen::Matrix4d> flange_pose_derivatives(const RobotModel& model,
                                                     const Eigen::VectorXd& joints);

}  // namespace pointcal::kinematics
