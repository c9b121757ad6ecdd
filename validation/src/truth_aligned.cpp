#include "pointcal/validation/truth_aligned.hpp"

#include <cmath>
#include <optional>
#include <random>
#include <stdexcept>

#include <Eigen/QR>

#include "pointcal/kinematics/beam_optics.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/inverse_kinematics.hpp"
#include "pointcal/kinematics/target_geometry.hpp"
#include "seeds.hpp"

namespace pointcal::validation {
namespace {

// The chain's true crossings at readings q (true joints q + delta); false
// when the beam misses a PSD plane.
bool true_crossings(const sim::WorldTruth& truth, const kinematics::Target& target, const Eigen::VectorXd& q,
                    Eigen::VectorXd& readings) {
  const Eigen::Isometry3d T_base_flange = kinematics::flange_pose(truth.robot, q, truth.joint_offsets_rad);
  const kinematics::Ray<double> ray{T_base_flange * truth.laser.origin_flange_mm,
                                    T_base_flange.linear() * truth.laser.direction_flange.normalized()};
  std::vector<Eigen::Isometry3d> T_base_psd;
  for (const auto& id : target.chain)
    T_base_psd.push_back(truth.T_base_fixture *
                         truth.fixture.psds[static_cast<std::size_t>(truth.fixture.psd_index(id))].T_fixture_psd);
  std::vector<Eigen::Vector2d> xy(target.chain.size());
  std::vector<Eigen::Vector3d> points(target.chain.size());
  if (kinematics::trace_chain<double>(ray, T_base_psd, xy, points) != static_cast<int>(target.chain.size())) return false;
  readings.resize(2 * static_cast<Eigen::Index>(xy.size()));
  for (std::size_t k = 0; k < xy.size(); ++k) readings.segment<2>(2 * static_cast<Eigen::Index>(k)) = xy[k];
  return true;
}

// The target's true ideal line in the base frame for `pose`; none when the target has no ideal line.
std::optional<kinematics::Ray<double>> true_line_base(const sim::WorldTruth& truth, const kinematics::Target& target,
                                                      const servo::PlannedPose& pose) {
  std::optional<Eigen::Vector3d> direction;
  if (target.chain.size() == 1) direction = pose.direction_fixture;
  kinematics::Ray<double> line_fixture;
  try {
    line_fixture = kinematics::ideal_beam_fixture(truth.fixture, target, direction);
  } catch (const std::invalid_argument&) {
    return std::nullopt;
  }
  return kinematics::Ray<double>{truth.T_base_fixture * line_fixture.origin,
                                 truth.T_base_fixture.linear() * line_fixture.direction};
}

// The flange pose on the true line at the pose's distance whose roll about
// it is the planned pose's: the roll-0 reference of the true mount may
// differ from the nominal's (its axis choice depends on the mount), so the
// planned roll is measured against the true mount's roll 0.
Eigen::Isometry3d planned_roll_on_line(const sim::WorldTruth& truth, const servo::PlannedPose& pose,
                                       const kinematics::Ray<double>& line_base, const servo::SessionOptions& session) {
  const Eigen::Isometry3d T_roll0 =
      kinematics::flange_pose_on_line(truth.laser, line_base, pose.distance_mm, 0.0, session.plan.roll_reference_base);
  const Eigen::Vector3d u = line_base.direction.normalized();
  const Eigen::Vector3d laser_u = truth.laser.direction_flange.normalized();
  const Eigen::Vector3d e =
      std::abs(laser_u.x()) < std::abs(laser_u.y()) ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  Eigen::Vector3d a = T_roll0.linear() * e, b = pose.T_base_flange.linear() * e;
  a -= a.dot(u) * u;
  b -= b.dot(u) * u;
  const double roll = std::atan2(u.dot(a.cross(b)), a.dot(b));
  return kinematics::flange_pose_on_line(truth.laser, line_base, pose.distance_mm, roll, session.plan.roll_reference_base);
}

// The true arm's joints putting the beam on `line_base` at the pose's distance and planned roll, on the planned
// joints' branch; none when there are none.
std::optional<Eigen::VectorXd> true_line_joints(const sim::WorldTruth& truth, const servo::PlannedPose& pose,
                                                const kinematics::Ray<double>& line_base,
                                                const servo::SessionOptions& session) {
  // An arm with fewer than six joints is planned with the roll free (as
  // servo's planner does): put it on the true beam, whatever its roll.
  std::optional<Eigen::VectorXd> q;
  if (truth.robot.joint_count() < 6) {
    const auto on_beam = kinematics::beam_inverse_kinematics(truth.robot, truth.laser, line_base, pose.distance_mm,
                                                             truth.joint_offsets_rad, pose.joints);
    if (!on_beam.empty()) q = on_beam.front();
  } else {
    const Eigen::Isometry3d T_goal = planned_roll_on_line(truth, pose, line_base, session);
    q = kinematics::nearest_inverse_kinematics(truth.robot, T_goal, truth.joint_offsets_rad, pose.joints);
  }
  // The servo starts from the planned joints and stays on their branch.
  if (!q || (*q - pose.joints).cwiseAbs().maxCoeff() > 0.1) return std::nullopt;
  return q;
}

// The central-difference Jacobian (m crossings by the joints) of the true crossings at q; none when the beam misses.
std::optional<Eigen::MatrixXd> crossing_jacobian(const sim::WorldTruth& truth, const kinematics::Target& target,
                                                 const Eigen::VectorXd& q, Eigen::Index m) {
  const Eigen::Index n = q.size();
  Eigen::MatrixXd J(m, n);
  const double h = 1e-7;
  bool ok = true;
  for (Eigen::Index j = 0; j < n && ok; ++j) {
    Eigen::VectorXd qp = q, qm = q, cp, cm;
    qp[j] += h;
    qm[j] -= h;
    ok = true_crossings(truth, target, qp, cp) && true_crossings(truth, target, qm, cm);
    if (ok) J.col(j) = (cp - cm) / (2 * h);
  }
  if (!ok) return std::nullopt;
  return J;
}

// The joints the servo would command for `pose`: on the true line, then moved so the crossings sit at a residual
// drawn within the fine tolerance; none when the pose is unreachable in the true world.
std::optional<Eigen::VectorXd> commanded_joints(const sim::WorldTruth& truth, const servo::PlannedPose& pose,
                                                const kinematics::Target& target,
                                                const servo::SessionOptions& session, std::mt19937_64& rng,
                                                std::uniform_real_distribution<double>& within) {
  const std::optional<kinematics::Ray<double>> line_base = true_line_base(truth, target, pose);
  if (!line_base) return std::nullopt;
  const std::optional<Eigen::VectorXd> q = true_line_joints(truth, pose, *line_base, session);
  if (!q) return std::nullopt;
  Eigen::VectorXd c0;
  if (!true_crossings(truth, target, *q, c0)) return std::nullopt;
  // Minimum-norm joint change that moves the crossings to the drawn residual.
  const Eigen::Index n = q->size(), m = c0.size();
  const std::optional<Eigen::MatrixXd> J = crossing_jacobian(truth, target, *q, m);
  if (!J) return std::nullopt;
  Eigen::VectorXd goal(m);
  for (Eigen::Index k = 0; k < m; ++k) goal[k] = within(rng);
  const Eigen::VectorXd q_command = *q + J->completeOrthogonalDecomposition().solve(goal - c0);
  bool inside = true;
  for (Eigen::Index j = 0; j < n; ++j)
    inside = inside && q_command[j] >= truth.robot.joints[static_cast<std::size_t>(j)].min_rad &&
             q_command[j] <= truth.robot.joints[static_cast<std::size_t>(j)].max_rad;
  if (!inside) return std::nullopt;
  return q_command;
}

// Moves the simulated arm to `q_command` and reads the PSDs into record `record_id`; none when a chain PSD is dark.
std::optional<records::Record> read_record(sim::World& world, const kinematics::Target& target,
                                           const Eigen::VectorXd& q_command, int record_id) {
  records::Record record;
  record.id = record_id;
  record.target = target.id;
  record.joints = world.arm().move_to(q_command);
  for (const auto& [id, reading] : world.psds().read())
    if (reading) record.psd[id] = *reading;
  bool lit = true;
  for (const auto& id : target.chain) lit = lit && record.psd.count(id);
  if (!lit) return std::nullopt;
  return record;
}

}  // namespace

// The records the servo would produce for `plan` in the trial's true world:
// each pose exactly on its target's true ideal line (true laser, true arm),
// then the noiseless crossings moved to a point drawn uniformly within the
// fine tolerance (the residual the servo stops at), then read through the
// simulator (joint scatter, quantisation, PSD noise, optics).
std::vector<records::Record> truth_aligned_records(sim::World& world, const servo::PosePlan& plan,
                                                 const servo::SessionOptions& session, std::uint64_t seed,
                                                 std::string& skipped) {
  const sim::WorldTruth& truth = world.truth();
  std::mt19937_64 rng(splitmix64(seed ^ 0x616c69676eULL));
  const double tol = session.fine.tolerance_mm;
  std::uniform_real_distribution<double> within(-tol, tol);
  std::vector<records::Record> records;
  int unreachable = 0, dark = 0;
  world.laser().set_on(true);
  for (const servo::PlannedPose& pose : plan.poses) {
    const kinematics::Target& target = truth.fixture.targets.at(static_cast<std::size_t>(pose.target_index));
    const std::optional<Eigen::VectorXd> q_command = commanded_joints(truth, pose, target, session, rng, within);
    if (!q_command) {
      ++unreachable;
      continue;
    }
    std::optional<records::Record> record = read_record(world, target, *q_command, static_cast<int>(records.size()));
    if (!record) {
      ++dark;  // the joint scatter or a reflection left a chain PSD dark: the servo would not record it
      continue;
    }
    records.push_back(std::move(*record));
  }
  if (unreachable || dark)
    skipped = std::to_string(unreachable) + " poses unreachable in the true world, " + std::to_string(dark) +
              " with a chain PSD dark";
  return records;
}

}  // namespace pointcal::validation
