#pragma once
/// Inverse kinematics: every joint reading q that puts the flange at a pose.
///
/// Arms with a spherical wrist whose first three joints have parallel
/// shoulder and elbow axes (the IRB 120 / PUMA family, in either DH
/// convention) get the closed form with all of its up to 8 solutions; any
/// other arm (UR5's wrist is not spherical) gets damped least squares from
/// the seed and from a deterministic set of restarts. Every returned solution
/// honours the joint limits (angles are wrapped by 2 pi into the limits where
/// that is possible) and reproduces the target to the tolerance.

#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/kinematics/robot_model.hpp"

namespace pointcal::kinematics {

struct IkOptions {
  double position_tolerance_mm = 1e-7;    ///< accepted flange position error
  double orientation_tolerance_rad = 1e-9;  ///< accepted flange orientation error
  int max_iterations = 200;               ///< per damped least-squares start
  int restarts = 16;                      ///< extra deterministic starts (numeric IK only)
  double damping = 1e-3;                  ///< Levenberg damping of the numeric IK
};

/// True when `model` has the structure the closed form needs.
bool has_closed_form_ik(const RobotModel& model);

/// All distinct joint readings q (within limits) with
/// flange_pose(model, q, delta) == T_base_flange, sorted by distance to `seed_q`.
/// Empty when the pose is unreachable. `delta` are zero offsets to honour
/// (pass zeros for the nominal model).
std::vector<Eigen::VectorXd> inverse_kinematics(const RobotModel& model, const Eigen::Isometry3d& T_base_flange,
                                                const Eigen::VectorXd& delta, const Eigen::VectorXd& seed_q,
                                                const IkOptions& options = {});

/// The solution nearest to `seed_q`, or std::nullopt when unreachable.
std::optional<Eigen::VectorXd> nearest_inverse_kinematics(const RobotModel& model,
                                                          const Eigen::Isometry3d& T_base_flange,
                                                          const Eigen::VectorXd& delta,
                                                          const Eigen::VectorXd& seed_q,
                                                          const IkOptions& options = {});

}  // namespace pointcal::kinematics
