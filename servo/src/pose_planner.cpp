#include "pointcal/servo/pose_planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/QR>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/inverse_kinematics.hpp"
#include "pointcal/kinematics/jacobian.hpp"
#include "pointcal/kinematics/target_geometry.hpp"
#include "pointcal/vision/camera_geometry.hpp"
#include "pose_tour.hpp"

namespace pointcal::servo {
namespace {

constexpr double kPi = 3.141592653589793;

void require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument("plan_poses: " + message);
}

void validate_options(const PosePlanOptions& o) {
  require(o.default_poses_per_target >= 0, "default_poses_per_target must not be negative");
  for (const auto& [id, n] : o.poses_per_target) require(n >= 0, "poses_per_target." + id + " must not be negative");
  require(o.distance_min_mm > 0 && o.distance_min_mm <= o.distance_max_mm, "need 0 < distance_min_mm <= distance_max_mm");
  require(o.roll_min_rad <= o.roll_max_rad, "need roll_min_rad <= roll_max_rad");
  require(o.distance_steps >= 1 && o.roll_steps >= 1, "distance_steps and roll_steps must be at least 1");
  require(o.branch_min_difference_rad > 0, "branch_min_difference_rad must be positive");
  require(o.ik_branches >= 1, "ik_branches must be at least 1");
  require(o.cone_min_rad >= 0 && o.cone_min_rad <= o.cone_max_rad && o.cone_max_rad < kPi / 2,
          "need 0 <= cone_min_rad <= cone_max_rad < pi/2");
  require(o.cone_rings >= 1 && o.cone_azimuths >= 1, "cone_rings and cone_azimuths must be at least 1");
  require(o.joint_limit_margin_rad >= 0 && o.image_margin_px >= 0, "margins must not be negative");
  require(o.robust_rotation_rad >= 0 && o.robust_translation_mm >= 0 && std::isfinite(o.robust_rotation_rad) &&
              std::isfinite(o.robust_translation_mm),
          "robust_rotation_rad and robust_translation_mm must be finite and not negative");
  if (o.cone_axis_fixture) require(o.cone_axis_fixture->allFinite() && o.cone_axis_fixture->norm() > 0,
                                   "cone_axis_fixture must be finite and non-zero");
}

// Largest joint difference modulo 2 pi: 2 pi copies are the same configuration.
double wrapped_distance(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  double worst = 0.0;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    const double d = std::remainder(a[i] - b[i], 2 * kPi);
    worst = std::max(worst, std::abs(d));
  }
  return worst;
}

std::vector<double> spread(double lo, double hi, int n, bool half_open) {
  std::vector<double> values;
  if (n == 1) return {0.5 * (lo + hi)};
  const int divisions = half_open ? n : n - 1;
  for (int i = 0; i < n; ++i) values.push_back(lo + (hi - lo) * i / divisions);
  return values;
}

// Beam directions (fixture frame) a target may use: its ideal line for a
// chain of two or more; a cone for a one-PSD chain.
std::vector<Eigen::Vector3d> candidate_directions(const kinematics::Fixture& fixture, const kinematics::Target& target,
                                                  const PosePlanOptions& o) {
  if (target.chain.size() >= 2) return {kinematics::ideal_beam_fixture(fixture, target).direction};
  const auto& psd = fixture.psds[static_cast<std::size_t>(fixture.psd_index(target.chain[0]))];
  const Eigen::Vector3d n0 = psd.T_fixture_psd.linear().col(2);
  Eigen::Vector3d axis = o.cone_axis_fixture ? o.cone_axis_fixture->normalized() : Eigen::Vector3d(0, 0, -1);
  if (!o.cone_axis_fixture && !(axis.dot(n0) < -0.2)) axis = -n0;
  // Any perpendicular pair spans the azimuths.
  Eigen::Vector3d e1 = axis.unitOrthogonal(), e2 = axis.cross(e1);
  std::vector<Eigen::Vector3d> directions;
  for (double polar : spread(o.cone_min_rad, o.cone_max_rad, o.cone_rings, false))
    for (double azimuth : spread(-kPi, kPi, o.cone_azimuths, true)) {
      const Eigen::Vector3d u =
          std::cos(polar) * axis + std::sin(polar) * (std::cos(azimuth) * e1 + std::sin(azimuth) * e2);
      if (u.dot(n0) < -0.1) directions.push_back(u.normalized());  // must meet the active face
    }
  return directions;
}

// Whether joints `q`, feasible for `pose`, stay feasible on the same IK
// branch when the flange pose is disturbed by o.robust_* (see PosePlanOptions).
// Linearised (one Jacobian, one least-squares step per disturbance, checked
// by FK): a step the Jacobian cannot make small and accurate (the edge of
// the workspace, a singularity) counts as infeasible.
bool robustly_feasible(const CellModel& model, const Eigen::Isometry3d& T_base_fixture, const kinematics::Target& target,
                       const PlannedPose& pose, const Eigen::VectorXd& q, const PosePlanOptions& o) {
  if (o.robust_rotation_rad == 0 && o.robust_translation_mm == 0) return true;
  const kinematics::Matrix6X J = kinematics::geometric_jacobian(model.robot, q);
  const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> solve(J);
  const Eigen::Isometry3d T0 = kinematics::flange_pose(model.robot, q);
  const Eigen::Vector3d lever = T0.translation() - pose.line_base.origin;
  for (int axis = 0; axis < 3; ++axis)
    for (double sign : {-1.0, 1.0}) {
      const Eigen::Vector3d e = sign * Eigen::Vector3d::Unit(axis);
      Eigen::Matrix<double, 6, 1> twists[2];
      twists[0] << o.robust_rotation_rad * e.cross(lever), o.robust_rotation_rad * e;  // about chain[0]'s centre
      twists[1] << o.robust_translation_mm * e, Eigen::Vector3d::Zero();
      for (const auto& twist : twists) {
        if (twist.isZero()) continue;
        const Eigen::VectorXd dq = solve.solve(twist);
        if (!dq.allFinite() || dq.cwiseAbs().maxCoeff() > 0.5 * o.branch_min_difference_rad) return false;
        const Eigen::VectorXd q1 = q + dq;
        const Eigen::Isometry3d T1 = kinematics::flange_pose(model.robot, q1);
        const Eigen::Vector3d moved = T1.translation() - T0.translation();
        const double turned = Eigen::AngleAxisd(T0.linear().transpose() * T1.linear()).angle();
        const double v = twist.head<3>().norm(), w = twist.tail<3>().norm();
        if ((moved - twist.head<3>()).norm() > 0.2 * v + 0.05 || std::abs(turned - w) > 0.2 * w + 1e-4) return false;
        if (check_pose(model, T_base_fixture, target, q1, o) != PoseCheck::ok) return false;
      }
    }
  return true;
}

}  // namespace

const char* to_string(PoseCheck check) {
  switch (check) {
    case PoseCheck::ok: return "ok";
    case PoseCheck::unreachable: return "no IK solution";
    case PoseCheck::joint_limit: return "outside the joint limits";
    case PoseCheck::clearance: return "arm or camera too close to the fixture";
    case PoseCheck::camera_view: return "camera does not see the first PSD";
  }
  return "?";
}

PoseCheck check_pose(const CellModel& model, const Eigen::Isometry3d& T_base_fixture, const kinematics::Target& target,
                     const Eigen::VectorXd& q, const PosePlanOptions& o) {
  const auto& robot = model.robot;
  for (int i = 0; i < robot.joint_count(); ++i) {
    const auto& j = robot.joints[static_cast<std::size_t>(i)];
    if (q[i] < j.min_rad + o.joint_limit_margin_rad || q[i] > j.max_rad - o.joint_limit_margin_rad)
      return PoseCheck::joint_limit;
  }
  const Eigen::Isometry3d T_fixture_base = T_base_fixture.inverse();
  const Eigen::Isometry3d T_base_flange = kinematics::flange_pose(robot, q);
  const Eigen::Isometry3d T_base_camera = T_base_flange * model.camera.T_flange_camera;
  const Eigen::Vector3d clear_base[3] = {T_base_flange.translation(), T_base_camera.translation(),
                                         T_base_flange * model.laser.origin_flange_mm};
  for (const Eigen::Vector3d& p_base : clear_base)
    if ((T_fixture_base * p_base).z() < o.clearance_mm) return PoseCheck::clearance;
  // Links passing over the plate: their origins must clear it (the base's
  // own links may sit below a raised plate beside it).
  const Eigen::Vector4d box = fixture_footprint_mm(model.fixture);
  const auto frames = kinematics::link_frames(robot, q);
  for (std::size_t i = 1; i < frames.size(); ++i) {
    const Eigen::Vector3d p = T_fixture_base * frames[i].translation();
    const double m = o.arm_clearance_mm;
    if (p.x() > box[0] - m && p.x() < box[1] + m && p.y() > box[2] - m && p.y() < box[3] + m && p.z() < m)
      return PoseCheck::clearance;
  }
  // The camera sees chain[0]'s centre, in the image and from its face side.
  const auto& psd = model.fixture.psds[static_cast<std::size_t>(model.fixture.psd_index(target.chain[0]))];
  const Eigen::Isometry3d T_camera_fixture = T_base_camera.inverse() * T_base_fixture;
  const auto pixel = vision::project_fixture_point(model.camera, T_camera_fixture, psd.T_fixture_psd.translation());
  if (!pixel) return PoseCheck::camera_view;
  if (pixel->x() < o.image_margin_px || pixel->x() > model.camera.width_px - 1 - o.image_margin_px ||
      pixel->y() < o.image_margin_px || pixel->y() > model.camera.height_px - 1 - o.image_margin_px)
    return PoseCheck::camera_view;
  const Eigen::Vector3d camera_in_psd = (T_base_fixture * psd.T_fixture_psd).inverse() * T_base_camera.translation();
  if (!(camera_in_psd.z() > 0)) return PoseCheck::camera_view;
  return PoseCheck::ok;
}

namespace {

/// An arm with fewer than six joints reaches a given roll about the beam only
/// by chance: its poses are put on the beam with the roll left free.
bool roll_is_free(const CellModel& model) { return model.robot.joint_count() < 6; }

/// Joint readings (nominal model) that put the laser on `line_base` with its
/// origin `distance_mm` before the line's point, nearest `seed` first: at
/// `roll_rad` by the pose IK, or with the roll free by the beam IK.
std::vector<Eigen::VectorXd> joints_on_line(const CellModel& model, const kinematics::Ray<double>& line_base,
                                            double distance_mm, double roll_rad, const PosePlanOptions& o,
                                            const Eigen::VectorXd& seed) {
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(model.robot.joint_count());
  if (roll_is_free(model)) return kinematics::beam_inverse_kinematics(model.robot, model.laser, line_base, distance_mm, zero, seed);
  return kinematics::inverse_kinematics(
      model.robot, kinematics::flange_pose_on_line(model.laser, line_base, distance_mm, roll_rad, o.roll_reference_base),
      zero, seed);
}

/// `pose` (line, distance and roll set) at joints q: its flange pose, and
/// when the roll was free the roll q gives.
void place_at(const CellModel& model, const Eigen::VectorXd& q, const PosePlanOptions& o, PlannedPose& pose) {
  pose.joints = q;
  if (roll_is_free(model)) {
    pose.T_base_flange = kinematics::flange_pose(model.robot, q);
    pose.roll_rad = kinematics::roll_on_line(model.laser, pose.line_base, pose.T_base_flange, o.roll_reference_base);
  } else {
    pose.T_base_flange = kinematics::flange_pose_on_line(model.laser, pose.line_base, pose.distance_mm, pose.roll_rad,
                                                         o.roll_reference_base);
  }
}

// The IK branches of `pose` (line, distance and roll set) that pass every check, appended to `candidates`.
void add_branch_candidates(const CellModel& model, const Eigen::Isometry3d& T_base_fixture,
                           const kinematics::Target& target, const Eigen::VectorXd& q_reference, PlannedPose pose,
                           const PosePlanOptions& o, std::vector<PlannedPose>& candidates) {
  std::vector<Eigen::VectorXd> kept;
  for (const auto& q : joints_on_line(model, pose.line_base, pose.distance_mm, pose.roll_rad, o, q_reference)) {
    if (static_cast<int>(kept.size()) >= o.ik_branches) break;
    bool distinct = true;
    for (const auto& k : kept) distinct = distinct && wrapped_distance(q, k) > o.branch_min_difference_rad;
    if (!distinct) continue;
    const int branch = static_cast<int>(kept.size());
    kept.push_back(q);  // a refused solution still occupies its branch
    if (check_pose(model, T_base_fixture, target, q, o) != PoseCheck::ok) continue;
    // The margin is a six-joint flange twist; an arm with the roll
    // free is re-planned on the beam alone, which the check cannot judge.
    if (!roll_is_free(model) && !robustly_feasible(model, T_base_fixture, target, pose, q, o)) continue;
    place_at(model, q, o, pose);
    pose.branch = branch;
    candidates.push_back(pose);
  }
}

// Every feasible pose of target `t` over its beam directions, distances, rolls and IK branches.
std::vector<PlannedPose> feasible_candidates(const CellModel& model, const Eigen::Isometry3d& T_base_fixture,
                                             const Eigen::VectorXd& q_reference, std::size_t t,
                                             const std::vector<double>& distances, const std::vector<double>& rolls,
                                             const PosePlanOptions& o) {
  const auto& target = model.fixture.targets[t];
  std::vector<PlannedPose> candidates;
  for (const Eigen::Vector3d& u_fixture : candidate_directions(model.fixture, target, o)) {
    const auto line_fixture = kinematics::ideal_beam_fixture(model.fixture, target, u_fixture);
    const kinematics::Ray<double> line_base{T_base_fixture * line_fixture.origin,
                                            T_base_fixture.linear() * line_fixture.direction};
    for (double distance : distances)
      for (double roll : rolls) {
        PlannedPose pose;
        pose.target = target.id;
        pose.target_index = static_cast<int>(t);
        pose.distance_mm = distance;
        pose.roll_rad = roll;
        pose.direction_fixture = line_fixture.direction;
        pose.line_base = line_base;
        add_branch_candidates(model, T_base_fixture, target, q_reference, pose, o, candidates);
      }
  }
  return candidates;
}

// Farthest-point selection in joint space, seeded by the candidate nearest the reference.
std::vector<PlannedPose> select_spread(const std::vector<PlannedPose>& candidates, int wanted,
                                       const Eigen::VectorXd& q_reference, const PosePlanOptions& o) {
  std::vector<PlannedPose> chosen;
  if (candidates.empty()) return chosen;
  std::vector<double> nearest(candidates.size(), std::numeric_limits<double>::infinity());
  std::size_t pick = 0;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const double d = (candidates[i].joints - q_reference).norm();
    if (d < best) best = d, pick = i;
  }
  while (static_cast<int>(chosen.size()) < wanted &&
         static_cast<int>(chosen.size()) < static_cast<int>(candidates.size())) {
    chosen.push_back(candidates[pick]);
    nearest[pick] = -1.0;
    double far = -1.0;
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      if (nearest[i] < 0) continue;
      nearest[i] = std::min(nearest[i], (candidates[i].joints - candidates[pick].joints).norm());
      if (nearest[i] > far) far = nearest[i], pick = i;
    }
    if (far < 0) break;
    if (!o.spread_in_joint_space) {
      // Next: the remaining candidate nearest the reference.
      double near = std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i < candidates.size(); ++i)
        if (nearest[i] >= 0 && (candidates[i].joints - q_reference).norm() < near)
          near = (candidates[i].joints - q_reference).norm(), pick = i;
    }
  }
  return chosen;
}

}  // namespace

void detail::append_nearest_neighbour_tour(const std::vector<PlannedPose>& chosen, const Eigen::VectorXd& q_reference,
                                           std::vector<PlannedPose>& poses) {
  Eigen::VectorXd at = q_reference;
  std::vector<bool> used(chosen.size(), false);
  for (std::size_t n = 0; n < chosen.size(); ++n) {
    std::size_t next = 0;  // the first unused pose, kept when no distance compares (NaN joints)
    while (used[next]) ++next;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < chosen.size(); ++i) {
      if (used[i]) continue;
      const double d = (chosen[i].joints - at).norm();
      if (d < best) best = d, next = i;
    }
    used[next] = true;
    poses.push_back(chosen[next]);
    at = chosen[next].joints;
  }
}

std::optional<PlannedPose> plan_single_pose(const CellModel& model, const Eigen::Isometry3d& T_base_fixture,
                                            const PlannedPose& spec, const Eigen::VectorXd& q_seed,
                                            const PosePlanOptions& options, PoseCheck* refused) {
  const auto& target = model.fixture.targets.at(static_cast<std::size_t>(spec.target_index));
  const kinematics::Ray<double> line_fixture = kinematics::ideal_beam_fixture(model.fixture, target, spec.direction_fixture);
  PlannedPose pose = spec;
  pose.line_base = {T_base_fixture * line_fixture.origin, T_base_fixture.linear() * line_fixture.direction};
  PoseCheck first_refusal = PoseCheck::unreachable;
  bool first = true;
  for (const auto& q : joints_on_line(model, pose.line_base, spec.distance_mm, spec.roll_rad, options, q_seed)) {
    const PoseCheck check = check_pose(model, T_base_fixture, target, q, options);
    if (first) first_refusal = check, first = false;
    if (check != PoseCheck::ok) continue;
    place_at(model, q, options, pose);
    return pose;
  }
  if (refused) *refused = first_refusal;
  return std::nullopt;
}

PosePlan plan_poses(const CellModel& model, const Eigen::Isometry3d& T_base_fixture, const Eigen::VectorXd& q_reference,
                    const PosePlanOptions& o) {
  model.validate();
  validate_options(o);
  require(q_reference.size() == model.robot.joint_count(),
          "q_reference has " + std::to_string(q_reference.size()) + " values, the robot " +
              std::to_string(model.robot.joint_count()) + " joints");
  require(q_reference.allFinite() && T_base_fixture.matrix().allFinite(),
          "q_reference and T_base_fixture must be finite");

  const auto distances = spread(o.distance_min_mm, o.distance_max_mm, o.distance_steps, false);
  const bool full_circle = o.roll_max_rad - o.roll_min_rad >= 2 * kPi - 1e-9;
  // With the roll free one solve per line and distance finds every branch;
  // the roll range does not apply (the arm has one roll per beam and branch).
  const auto rolls = roll_is_free(model) ? std::vector<double>{o.roll_min_rad}
                                         : spread(o.roll_min_rad, o.roll_max_rad, o.roll_steps, full_circle);

  PosePlan plan;
  std::vector<PlannedPose> chosen_all;
  for (std::size_t t = 0; t < model.fixture.targets.size(); ++t) {
    const auto& target = model.fixture.targets[t];
    const auto found = o.poses_per_target.find(target.id);
    const int wanted = found != o.poses_per_target.end() ? found->second : o.default_poses_per_target;
    if (wanted == 0) continue;

    const std::vector<PlannedPose> candidates =
        feasible_candidates(model, T_base_fixture, q_reference, t, distances, rolls, o);
    plan.feasible_candidates[target.id] = static_cast<int>(candidates.size());
    const std::vector<PlannedPose> chosen = select_spread(candidates, wanted, q_reference, o);
    if (static_cast<int>(chosen.size()) < wanted)
      plan.messages.push_back("target " + target.id + ": " + std::to_string(chosen.size()) + " of " +
                              std::to_string(wanted) + " poses planned (" + std::to_string(candidates.size()) +
                              " feasible candidates)");
    chosen_all.insert(chosen_all.end(), chosen.begin(), chosen.end());
  }
  detail::append_nearest_neighbour_tour(chosen_all, q_reference, plan.poses);
  return plan;
}

}  // namespace pointcal::servo
