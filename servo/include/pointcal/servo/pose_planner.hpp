#pragma once
/// The poses a session aligns: for each target of the fixture, flange poses
/// that put the nominal laser on the target's ideal beam line at different
/// distances along it, rolls about it and arm configurations (IK branches);
/// for a one-PSD target (a point constraint) the beam direction varies in a
/// cone. Every planned pose is inside the joint limits (with a margin), keeps
/// the flange, laser and camera above the plate and the arm's wrist and elbow
/// above it where they pass over it, and lets the camera see the first PSD.
///
/// Frames and units as CONTRACT.md §1: mm, rad, T_a_b maps b to a.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/kinematics/beam_optics.hpp"
#include "pointcal/servo/cell_model.hpp"

namespace pointcal::servo {

struct PosePlanOptions {
  /// Poses per target id; a target not listed gets `default_poses_per_target`.
  std::map<std::string, int> poses_per_target;
  int default_poses_per_target = 8;

  /// Laser origin distance before chain[0]'s centre, mm: `distance_steps`
  /// values spread evenly over [min, max].
  double distance_min_mm = 110.0;
  double distance_max_mm = 200.0;
  int distance_steps = 4;
  /// Roll about the beam, rad (0: the laser's reference axis along
  /// `roll_reference_base`): `roll_steps` values over [min, max).
  double roll_min_rad = -3.141592653589793;
  double roll_max_rad = 3.141592653589793;
  int roll_steps = 24;
  Eigen::Vector3d roll_reference_base = Eigen::Vector3d::UnitX();

  /// Distinct arm configurations (IK solutions, nearest the reference first,
  /// 2 pi copies not counted) tried for each line pose.
  int ik_branches = 2;
  /// Two solutions are distinct configurations when some joint differs by
  /// more than this, modulo 2 pi (rad).
  double branch_min_difference_rad = 0.5;

  /// One-PSD targets: beam directions at polar angles in [cone_min, cone_max]
  /// about `cone_axis_fixture` (unit, fixture frame, the way the light
  /// travels; absent: fixture -z when it meets the PSD's face, else -normal),
  /// `cone_rings` polar values times `cone_azimuths` azimuths.
  double cone_min_rad = 0.15;
  double cone_max_rad = 0.40;
  int cone_rings = 2;
  int cone_azimuths = 6;
  std::optional<Eigen::Vector3d> cone_axis_fixture;

  double joint_limit_margin_rad = 0.05;  ///< planned joints stay this far inside the limits
  double clearance_mm = 40.0;            ///< flange, laser and camera at least this far above the plate (z = 0)
  double arm_clearance_mm = 20.0;        ///< link origins over the plate's footprint at least this far above it
  double image_margin_px = 60.0;         ///< chain[0]'s centre at least this far inside the image
  /// A candidate is planned only when it stays feasible (check_pose, IK
  /// branch kept) with its flange pose rotated by +-`robust_rotation_rad`
  /// about each base axis through chain[0]'s centre and moved by
  /// +-`robust_translation_mm` along each: the session re-plans each pose
  /// under the refined fixture and laser-mount estimate (a mount refined by
  /// 1 deg turns the flange by as much), and a pose at the edge of the
  /// workspace or of the image would then fail. 0 and 0: no such check.
  double robust_rotation_rad = 0.02;
  double robust_translation_mm = 2.0;
  /// Selection: poses are picked far apart in joint space (farthest-point),
  /// starting from the one nearest the reference, then ordered as a
  /// nearest-neighbour tour so that moves stay short.
  bool spread_in_joint_space = true;
};

/// One planned pose: a target, where on its line, and the joints that get there.
struct PlannedPose {
  std::string target;          ///< fixture target id
  int target_index = 0;        ///< index in fixture.targets
  double distance_mm = 0.0;    ///< laser origin before chain[0]'s centre
  double roll_rad = 0.0;       ///< about the beam
  Eigen::Vector3d direction_fixture = Eigen::Vector3d::Zero();  ///< unit beam direction, fixture frame
  kinematics::Ray<double> line_base;  ///< the ideal beam in the base frame (origin: chain[0]'s centre)
  Eigen::Isometry3d T_base_flange = Eigen::Isometry3d::Identity();
  Eigen::VectorXd joints;      ///< nominal IK solution, rad
  int branch = 0;              ///< 0: the IK solution nearest the reference, 1: the next distinct one, ...
};

struct PosePlan {
  std::vector<PlannedPose> poses;     ///< in execution order
  std::map<std::string, int> feasible_candidates;  ///< per target: candidates that passed every check
  /// Per target whose request could not be met, why (e.g. "target P: 3 of 8 poses, 3 feasible candidates").
  std::vector<std::string> messages;
};

/// Why a candidate pose was refused (the planner's and the session's checks).
enum class PoseCheck { ok, unreachable, joint_limit, clearance, camera_view };
const char* to_string(PoseCheck check);

/// Checks nominal joints `q` for a pose on `target`: limits (with margin),
/// clearance of flange, laser, camera and arm above the plate, and the camera
/// seeing chain[0]'s centre from its face side.
PoseCheck check_pose(const CellModel& model, const Eigen::Isometry3d& T_base_fixture, const kinematics::Target& target,
                     const Eigen::VectorXd& q, const PosePlanOptions& options);

/// Plans the session's poses for fixture estimate `T_base_fixture`, IK
/// solutions taken nearest `q_reference` (the view pose, say).
/// Throws std::invalid_argument for a bad model, a `q_reference` of the wrong
/// size, or options out of range (negative counts, min > max, zero steps).
PosePlan plan_poses(const CellModel& model, const Eigen::Isometry3d& T_base_fixture,
                    const Eigen::VectorXd& q_reference, const PosePlanOptions& options = {});

/// The nominal flange pose and joints for one pose spec (target, distance,
/// roll, direction for a one-PSD chain), nearest to `q_seed`, or nullopt when
/// no IK solution passes check_pose. Used to re-plan a pose for an updated
/// fixture estimate. `refused` (when given) gets why the IK solution nearest
/// `q_seed` was refused (unreachable: no IK solution at all).
std::optional<PlannedPose> plan_single_pose(const CellModel& model, const Eigen::Isometry3d& T_base_fixture,
                                            const PlannedPose& spec, const Eigen::VectorXd& q_seed,
                                            const PosePlanOptions& options = {}, PoseCheck* refused = nullptr);

}  // namespace pointcal::servo
