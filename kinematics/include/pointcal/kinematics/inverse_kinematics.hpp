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

#include "pointcal/kinematics/beam_optics.hpp"
#include "pointcal/kinematics/laser_beam.hpp"
#include "pointcal/kinematics/robot_model.hpp"

namespace pointcal::kinematics {

struct IkOptions {
  double position_tolerance_mm = 1e-7;    ///< accepted flange position error (norm)
  double orientation_tolerance_rad = 1e-9;  ///< accepted flange orientation error (rotation angle)
  int max_iterations = 200;               ///< per damped least-squares start
  int restarts = 16;                      ///< extra deterministic starts (numeric IK only)
  double damping = 1e-3;                  ///< initial Levenberg damping, relative to the mean diagonal of J^T J
  double max_step_rad = 0.5;              ///< largest joint change of one damped least-squares step
  /// false: ignore the joint limits. The closed form then returns each branch
  /// once with its angles wrapped into (-pi, pi] (no 2 pi copies), and the
  /// numeric IK does not project onto the limits.
  bool enforce_limits = true;
  /// Solutions closer than this (max abs joint difference, rad) count as one.
  double distinct_tolerance_rad = 1e-7;
};

/// Where a point fixed in the flange frame can be, whatever the readings:
/// within `radius_mm` of `centre_base` (link 0's origin, in the base frame).
/// Every standard-DH link (to_standard_dh, exact for any convention) moves
/// its frame by hypot(a, d) whatever its angle (every joint turns), so the
/// radius is the sum of those plus the point's distance from the last
/// link's origin. An upper bound, reached only by arms that can stretch
/// every link along one line; the numeric IK gives up on targets beyond it
/// at once instead of after every restart.
struct ReachBound {
  Eigen::Vector3d centre_base = Eigen::Vector3d::Zero();
  double radius_mm = 0.0;
  bool contains(const Eigen::Vector3d& p_base, double slack_mm = 0.0) const {
    return (p_base - centre_base).norm() <= radius_mm + slack_mm;
  }
};
ReachBound reach_bound(const RobotModel& model, const Eigen::Vector3d& point_flange_mm = Eigen::Vector3d::Zero());

/// True when `model` has the structure the closed form needs, after it is
/// re-expressed in standard DH (to_standard_dh): 6 joints, a4 = a5 = a6 = 0
/// and d5 = 0 (spherical wrist, flange on axis 6), sin(alpha2) = 0 and
/// sin(alpha1) != 0 (shoulder and elbow axes parallel, perpendicular to
/// axis 1), a2 != 0, hypot(a3, d4 sin(alpha3)) != 0, sin(alpha4) != 0 and
/// sin(alpha5) != 0.
bool has_closed_form_ik(const RobotModel& model);

/// All distinct joint readings q (within limits) with
/// flange_pose(model, q, delta) == T_base_flange, sorted by Euclidean distance
/// to `seed_q`. Empty when the pose is unreachable. `delta` are zero offsets
/// to honour (pass zeros for the nominal model). `T_base_flange` in mm.
///
/// Closed form (has_closed_form_ik): the complete set, including the 2 pi
/// copies a joint range wider than 2 pi admits; at the wrist singularity
/// (axes 4 and 6 aligned) joint 4 keeps the seed's value, at the shoulder
/// singularity (wrist centre on axis 1) joint 1 does. Otherwise (any joint
/// count): the distinct solutions damped least squares reaches from the seed
/// and from `options.restarts` deterministic starts; for fewer than 6 joints
/// only poses the arm reaches exactly. Every solution is checked by FK
/// against the tolerances; the result never contains NaN.
///
/// Throws std::invalid_argument when the sizes of `delta` or `seed_q` differ
/// from the joint count, an input is not finite, or an option is out of range.
std::vector<Eigen::VectorXd> inverse_kinematics(const RobotModel& model, const Eigen::Isometry3d& T_base_flange,
                                                const Eigen::VectorXd& delta, const Eigen::VectorXd& seed_q,
                                                const IkOptions& options = {});

/// All distinct joint readings q (within limits) that put `laser` on the
/// base-frame line `line_base` with its origin `distance_mm` before
/// line_base.origin (as flange_pose_on_line), the roll about the beam left
/// free: five conditions, so an arm with fewer than six joints (which reaches
/// a given roll only by chance) can still be put on a beam. Damped least
/// squares from the seed and `options.restarts` deterministic starts, for
/// any joint count; sorted by distance to `seed_q`; every solution checked by
/// FK (laser origin within position_tolerance_mm, beam direction within
/// orientation_tolerance_rad). Empty when the arm cannot reach the beam.
/// Throws std::invalid_argument as inverse_kinematics, or when the laser's or
/// the line's direction is not a unit vector.
std::vector<Eigen::VectorXd> beam_inverse_kinematics(const RobotModel& model, const LaserBeam& laser,
                                                     const Ray<double>& line_base, double distance_mm,
                                                     const Eigen::VectorXd& delta, const Eigen::VectorXd& seed_q,
                                                     const IkOptions& options = {});

/// The solution nearest to `seed_q`, or std::nullopt when unreachable.
std::optional<Eigen::VectorXd> nearest_inverse_kinematics(const RobotModel& model,
                                                          const Eigen::Isometry3d& T_base_flange,
                                                          const Eigen::VectorXd& delta,
                                                          const Eigen::VectorXd& seed_q,
                                                          const IkOptions& options = {});

}  // namespace pointcal::kinematics
