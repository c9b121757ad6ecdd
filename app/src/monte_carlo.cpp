#include "pointcal/app/monte_carlo.hpp"
#include "pointcal/solver/verdict.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <random>
#include <sstream>
#include <optional>
#include <stdexcept>
#include <thread>

#include <Eigen/QR>
#include <yaml-cpp/yaml.h>

#include "pointcal/app/calibration_job.hpp"
#include "pointcal/app/simulation_job.hpp"
#include "pointcal/app/svg_chart.hpp"
#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/kinematics/beam_optics.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/inverse_kinematics.hpp"
#include "pointcal/kinematics/target_geometry.hpp"
#include "pointcal/kinematics/transform.hpp"
#include "pointcal/servo/pose_planner.hpp"
#include "pointcal/servo/session.hpp"
#include "pointcal/sim/world.hpp"

namespace pointcal::app {
namespace {

constexpr double kZ95 = 1.959963984540054;  // two-sided 95 % quantile of the standard normal

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

double non_negative(const datasets::YamlNode& v) {
  const double x = v.as_double();
  if (x < 0) v.fail("a number >= 0");
  return x;
}

// The trial's world: the scenario with new offsets, a moved fixture, and a
// new seed (so new PSD manufacturing errors and new noise draws).
struct TrialWorld {
  sim::Scenario scenario;
  Eigen::Isometry3d T_base_fixture_estimate = Eigen::Isometry3d::Identity();
};

TrialWorld draw_trial_world(const sim::Scenario& base, const MonteCarloRanges& ranges, std::uint64_t seed) {
  std::mt19937_64 rng(splitmix64(seed ^ 0x776f726c64ULL));
  std::uniform_real_distribution<double> unit_interval(-1.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  TrialWorld w{base, Eigen::Isometry3d::Identity()};
  sim::Scenario& s = w.scenario;
  s.seed = seed;
  double range = 0.0;
  if (ranges.offset_range_rad) {
    range = *ranges.offset_range_rad;
  } else {
    range = std::max(1e-3, base.truth.joint_offsets_rad.cwiseAbs().maxCoeff());
  }
  for (Eigen::Index i = 0; i < s.truth.joint_offsets_rad.size(); ++i)
    s.truth.joint_offsets_rad[i] = range * unit_interval(rng);

  const Eigen::Isometry3d T0 = base.truth.T_base_fixture;
  const Eigen::Vector3d shift(ranges.fixture_translation_mm * unit_interval(rng),
                              ranges.fixture_translation_mm * unit_interval(rng),
                              ranges.fixture_translation_mm * unit_interval(rng));
  const double yaw = ranges.fixture_yaw_rad * unit_interval(rng);
  const double tilt_x = ranges.fixture_tilt_rad * unit_interval(rng), tilt_y = ranges.fixture_tilt_rad * unit_interval(rng);
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(tilt_x, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(tilt_y, Eigen::Vector3d::UnitY())).toRotationMatrix();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R * T0.linear();
  T.translation() = T0.translation() + shift;
  s.truth.T_base_fixture = T;

  // The real PSDs and laser mount, drawn from the files' tolerances (the
  // priors the solver is given), where the files give one.
  if (ranges.geometry_from_tolerances) {
    s.truth.psds.clear();
    for (const kinematics::Psd& psd : base.fixture.psds) {
      if (!psd.tolerance) continue;
      const double p = psd.tolerance->position_mm, a = psd.tolerance->angle_rad;
      Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
      D.translation() = Eigen::Vector3d(p * normal(rng), p * normal(rng), 0.0);
      D.linear() = (Eigen::AngleAxisd(a * normal(rng), Eigen::Vector3d::UnitX()) *
                    Eigen::AngleAxisd(a * normal(rng), Eigen::Vector3d::UnitY())).toRotationMatrix();
      s.truth.psds.push_back({psd.id, psd.T_fixture_psd * D});
    }
    if (base.laser.tolerance) {
      const kinematics::LaserBeam& nominal = base.laser;
      const Eigen::Vector3d u = nominal.direction_flange.normalized();
      const Eigen::Vector3d e1 = u.unitOrthogonal(), e2 = u.cross(e1);
      const double p = nominal.tolerance->position_mm, a = nominal.tolerance->angle_rad;
      kinematics::LaserBeam real = nominal;
      real.tolerance.reset();
      real.origin_flange_mm = nominal.origin_flange_mm + p * normal(rng) * e1 + p * normal(rng) * e2;
      real.direction_flange = (u + a * normal(rng) * e1 + a * normal(rng) * e2).normalized();
      s.truth.laser = real;
    }
  }

  // What vision would hand the session: the truth off by a millimetre and a few mrad.
  const Eigen::Vector3d dt(normal(rng), normal(rng), normal(rng));
  const Eigen::Vector3d dr(normal(rng), normal(rng), normal(rng));
  Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
  E.linear() = Eigen::AngleAxisd(ranges.estimate_rotation_rad * dr.norm(),
                                 dr.norm() > 0 ? Eigen::Vector3d(dr.normalized()) : Eigen::Vector3d::UnitZ())
                   .toRotationMatrix() *
               T.linear();
  E.translation() = T.translation() + ranges.estimate_translation_mm * dt;
  w.T_base_fixture_estimate = E;
  return w;
}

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

// The true arm's joints putting the beam on `line_base` at the pose's distance and planned roll, on the planned
// joints' branch; none when there are none.
std::optional<Eigen::VectorXd> true_line_joints(const sim::WorldTruth& truth, const servo::PlannedPose& pose,
                                                const kinematics::Ray<double>& line_base,
                                                const servo::SessionOptions& session) {
  // The roll that keeps the planned flange orientation: the roll-0
  // reference of the true mount may differ from the nominal's (its axis
  // choice depends on the mount), so measure the planned pose's roll about
  // the line against the true mount's roll 0.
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
  const Eigen::Isometry3d T_goal = kinematics::flange_pose_on_line(truth.laser, line_base, pose.distance_mm, roll,
                                                                   session.plan.roll_reference_base);
  // An arm with fewer than six joints is planned with the roll free (as
  // servo's planner does): put it on the true beam, whatever its roll.
  std::optional<Eigen::VectorXd> q;
  if (truth.robot.joint_count() < 6) {
    const auto on_beam = kinematics::beam_inverse_kinematics(truth.robot, truth.laser, line_base, pose.distance_mm,
                                                             truth.joint_offsets_rad, pose.joints);
    if (!on_beam.empty()) q = on_beam.front();
  } else {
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

// A record sink that keeps everything in memory (the --session path).
class MemorySink : public servo::RecordSink {
 public:
  void append(const records::Record& record) override { records.push_back(record); }
  void append_frame(const cv::Mat&, records::CameraFrame) override {}
  std::string save_record_image(const cv::Mat&, int) override { return {}; }
  std::vector<records::Record> records;
};

std::string number(double v) {
  if (!std::isfinite(v)) return "n/a";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

}  // namespace

MonteCarloOptions::MonteCarloOptions() : solver(default_job_solver_options()) {}

MonteCarloRanges read_monte_carlo_ranges(const datasets::YamlNode& root) {
  MonteCarloRanges r;
  const auto section = root.optional("montecarlo");
  if (!section) return r;
  if (auto v = section->optional("offset_range_rad")) {
    r.offset_range_rad = v->as_double();
    if (!(*r.offset_range_rad > 0)) v->fail("a number > 0");
  }
  if (auto v = section->optional("fixture_translation_mm")) r.fixture_translation_mm = non_negative(*v);
  if (auto v = section->optional("fixture_yaw_rad")) r.fixture_yaw_rad = non_negative(*v);
  if (auto v = section->optional("fixture_tilt_rad")) r.fixture_tilt_rad = non_negative(*v);
  if (auto v = section->optional("estimate_translation_mm")) r.estimate_translation_mm = non_negative(*v);
  if (auto v = section->optional("estimate_rotation_rad")) r.estimate_rotation_rad = non_negative(*v);
  if (auto v = section->optional("geometry_from_tolerances")) r.geometry_from_tolerances = v->as_bool();
  return r;
}

std::uint64_t trial_seed(std::uint64_t seed, int trial) {
  return splitmix64(splitmix64(seed) + static_cast<std::uint64_t>(trial));
}

JointStatistics joint_statistics(int joint, const std::vector<double>& errors_rad, const std::vector<double>& sigmas_rad) {
  if (errors_rad.size() != sigmas_rad.size())
    throw std::invalid_argument("joint_statistics: " + std::to_string(errors_rad.size()) + " errors but " +
                                std::to_string(sigmas_rad.size()) + " sigmas");
  JointStatistics s;
  s.joint = joint;
  const std::size_t n = errors_rad.size();
  s.trials_identified = static_cast<int>(n);
  if (n == 0) return s;
  double sum = 0, sum_e2 = 0, sum_s2 = 0;
  int inside = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double e = errors_rad[k], sigma = sigmas_rad[k];
    if (!std::isfinite(e) || !std::isfinite(sigma) || !(sigma > 0))
      throw std::invalid_argument("joint_statistics: joint " + std::to_string(joint) + ", trial " + std::to_string(k) +
                                  ": error and sigma must be finite and sigma > 0");
    const double z = e / sigma;
    s.error_over_sigma.push_back(z);
    sum += z;
    sum_e2 += e * e;
    sum_s2 += sigma * sigma;
    if (std::abs(z) <= kZ95) ++inside;
  }
  s.error_over_sigma_mean = sum / static_cast<double>(n);
  double ss = 0;
  for (double z : s.error_over_sigma) ss += (z - s.error_over_sigma_mean) * (z - s.error_over_sigma_mean);
  s.error_over_sigma_std = n > 1 ? std::sqrt(ss / static_cast<double>(n - 1)) : 0.0;
  s.coverage_95 = static_cast<double>(inside) / static_cast<double>(n);
  s.rms_error_rad = std::sqrt(sum_e2 / static_cast<double>(n));
  s.rms_sigma_rad = std::sqrt(sum_s2 / static_cast<double>(n));
  return s;
}

TrialResult run_trial(const sim::Scenario& scenario, const MonteCarloOptions& options, int trial) {
  TrialResult r;
  r.trial = trial;
  r.seed = trial_seed(options.seed, trial);
  try {
    const TrialWorld w = draw_trial_world(scenario, options.ranges, r.seed);
    const sim::Scenario& s = w.scenario;
    r.true_offsets_rad = s.truth.joint_offsets_rad;
    const std::unique_ptr<sim::World> world = sim::make_world(s);
    const servo::SessionOptions session = session_options_from_scenario(s);
    datasets::Dataset dataset = dataset_header_of(s);
    std::optional<Eigen::Isometry3d> start;
    std::string skipped;
    if (options.session) {
      const servo::CellModel model{s.robot, s.laser, s.camera, s.fixture};
      servo::Session runner(model, session);
      MemorySink sink;
      const servo::SessionSummary summary =
          runner.run(servo::Devices{world->arm(), world->psds(), world->camera(), world->laser()}, sink);
      if (!summary.fixture_found) throw std::runtime_error("the camera never found the fixture: " + summary.fixture_message);
      r.planned = summary.planned;
      dataset.records = std::move(sink.records);
      start = summary.T_base_fixture;
    } else {
      const servo::CellModel model{s.robot, s.laser, s.camera, s.fixture};
      Eigen::VectorXd q_reference = s.session.view_joints.empty() ? world->readings() : s.session.view_joints.front();
      const servo::PosePlan plan = session.planner
                                       ? session.planner(model, w.T_base_fixture_estimate, q_reference)
                                       : servo::plan_poses(model, w.T_base_fixture_estimate, q_reference, session.plan);
      r.planned = static_cast<int>(plan.poses.size());
      dataset.records = truth_aligned_records(*world, plan, session, r.seed, skipped);
      start = w.T_base_fixture_estimate;
    }
    r.records = static_cast<int>(dataset.records.size());
    CalibrationJobOptions job;
    job.solver = options.solver;
    solver::CalibrationProblem problem = problem_from_dataset(dataset, job);
    problem.T_base_fixture_guess = start;
    const solver::CheckedCalibration checked = solver::calibrate_with_verdict(problem, options.solver);
    const solver::CalibrationResult& result = checked.result;
    r.accepted = checked.verdict.accepted;
    r.set_aside = static_cast<int>(checked.verdict.outliers.size());
    r.rejection = checked.verdict.rejection;
    r.offsets_rad = result.offsets_rad;
    r.sigma_rad = result.offsets_sigma_rad;
    r.identifiable = result.identifiable;
    r.reduced_chi2 = result.reduced_chi2;
    r.solved = result.converged;
    if (!r.solved) r.failure = result.status;
    if (!skipped.empty() && !r.solved) r.failure += " (" + skipped + ")";
  } catch (const std::exception& e) {
    r.solved = false;
    r.failure = e.what();
  }
  return r;
}

MonteCarloSummary run_monte_carlo(const sim::Scenario& scenario, const MonteCarloOptions& options,
                                  const TrialCallback& progress) {
  if (options.trials < 1) throw std::invalid_argument("--trials: expected at least 1, got " + std::to_string(options.trials));
  if (options.jobs < 1) throw std::invalid_argument("--jobs: expected at least 1, got " + std::to_string(options.jobs));
  MonteCarloSummary summary;
  summary.scenario = scenario.file;
  summary.options = options;
  summary.trials.resize(static_cast<std::size_t>(options.trials));
  std::atomic<int> next{0};
  std::mutex report;
  int done = 0;
  auto worker = [&]() {
    for (int t = next++; t < options.trials; t = next++) {
      TrialResult r = run_trial(scenario, options, t);
      std::lock_guard<std::mutex> lock(report);
      summary.trials[static_cast<std::size_t>(t)] = std::move(r);
      ++done;
      if (progress) progress(summary.trials[static_cast<std::size_t>(t)], done, options.trials);
    }
  };
  const int threads = std::min(options.jobs, options.trials);
  std::vector<std::thread> pool;
  for (int k = 1; k < threads; ++k) pool.emplace_back(worker);
  worker();
  for (auto& thread : pool) thread.join();

  const int n = scenario.robot.joint_count();
  std::vector<std::vector<double>> errors(static_cast<std::size_t>(n)), sigmas(static_cast<std::size_t>(n));
  std::vector<int> identified(static_cast<std::size_t>(n), 0);
  for (const TrialResult& r : summary.trials) {
    if (!r.solved) continue;
    ++summary.solved;
    if (r.accepted) ++summary.accepted;
    for (int j = 0; j < n; ++j) {
      const auto k = static_cast<std::size_t>(j);
      if (!r.identifiable[k] || !r.sigma_rad[k]) continue;
      ++identified[k];
      errors[k].push_back(r.offsets_rad[j] - r.true_offsets_rad[j]);
      sigmas[k].push_back(*r.sigma_rad[k]);
    }
  }
  if (summary.solved == 0) {
    throw std::runtime_error("montecarlo: no trial was solved; trial 1: " + summary.trials.front().failure);
  }
  for (int j = 0; j < n; ++j) {
    const auto k = static_cast<std::size_t>(j);
    JointStatistics s = joint_statistics(j + 1, errors[k], sigmas[k]);
    s.identifiable = identified[k] == summary.solved;
    summary.joints.push_back(std::move(s));
  }
  return summary;
}

std::string monte_carlo_yaml(const MonteCarloSummary& summary) {
  YAML::Emitter out;
  out.SetNullFormat(YAML::LowerNull);
  auto key_double = [&out](const char* key, double value) {
    out << YAML::Key << key << YAML::Value;
    datasets::emit_double(out, value);
  };
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "pointcal-montecarlo";
  out << YAML::Key << "version" << YAML::Value << 1;
  out << YAML::Key << "scenario" << YAML::Value;
  datasets::emit_string(out, summary.scenario);
  out << YAML::Key << "seed" << YAML::Value << summary.options.seed;
  out << YAML::Key << "records_from" << YAML::Value << (summary.options.session ? "session" : "truth");
  out << YAML::Key << "trials" << YAML::Value << static_cast<int>(summary.trials.size());
  out << YAML::Key << "solved" << YAML::Value << summary.solved;
  out << YAML::Key << "accepted" << YAML::Value << summary.accepted;
  out << YAML::Key << "joints" << YAML::Value << YAML::BeginSeq;
  for (const JointStatistics& j : summary.joints) {
    out << YAML::BeginMap;
    out << YAML::Key << "joint" << YAML::Value << j.joint;
    out << YAML::Key << "identifiable" << YAML::Value << j.identifiable;
    out << YAML::Key << "trials_identified" << YAML::Value << j.trials_identified;
    if (j.trials_identified > 0) {
      key_double("error_over_sigma_mean", j.error_over_sigma_mean);
      key_double("error_over_sigma_std", j.error_over_sigma_std);
      key_double("coverage_95", j.coverage_95);
      key_double("rms_error_rad", j.rms_error_rad);
      key_double("rms_sigma_rad", j.rms_sigma_rad);
    } else {
      for (const char* key :
           {"error_over_sigma_mean", "error_over_sigma_std", "coverage_95", "rms_error_rad", "rms_sigma_rad"})
        out << YAML::Key << key << YAML::Value << YAML::Null;
    }
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "failures" << YAML::Value;
  if (summary.solved == static_cast<int>(summary.trials.size())) out << YAML::Flow;  // "failures: []"
  out << YAML::BeginSeq;
  for (const TrialResult& r : summary.trials)
    if (!r.solved) {
      out << YAML::BeginMap << YAML::Key << "trial" << YAML::Value << r.trial + 1 << YAML::Key << "seed" << YAML::Value
          << r.seed << YAML::Key << "why" << YAML::Value;
      datasets::emit_string(out, r.failure);
      out << YAML::EndMap;
    }
  out << YAML::EndSeq;
  out << YAML::Key << "rejected" << YAML::Value << YAML::BeginSeq;
  for (const TrialResult& r : summary.trials)
    if (r.solved && !r.accepted) {
      out << YAML::BeginMap << YAML::Key << "trial" << YAML::Value << r.trial + 1 << YAML::Key << "seed" << YAML::Value
          << r.seed << YAML::Key << "why" << YAML::Value;
      datasets::emit_string(out, r.rejection);
      out << YAML::EndMap;
    }
  out << YAML::EndSeq;
  out << YAML::EndMap;
  if (!out.good()) throw std::logic_error("montecarlo emitter: " + out.GetLastError());
  return std::string(out.c_str()) + "\n";
}

std::string monte_carlo_html(const MonteCarloSummary& summary) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>pointcal Monte Carlo</title>\n"
       "<style>body{font-family:sans-serif;max-width:60em;margin:2em auto;color:#222}"
       "table{border-collapse:collapse}td,th{padding:.2em .6em;border-bottom:1px solid #ddd;text-align:right}"
       ".note{color:#666}</style></head><body>\n";
  h << "<h1>Monte Carlo check of the reported uncertainty</h1>\n<p class=\"note\">Scenario "
    << html_escape(summary.scenario) << " &middot; " << summary.trials.size() << " trials, " << summary.solved
    << " solved, " << summary.accepted << " accepted &middot; seed " << summary.options.seed << " &middot; records "
    << (summary.options.session ? "from the closed-loop session" : "aligned on the simulator's truth") << "</p>\n";
  h << "<p>Per joint, over the trials in which it was identified: error / reported &sigma; should have mean 0 and "
       "standard deviation 1, and the truth should lie in the reported 95&nbsp;% interval in 95&nbsp;% of the "
       "trials.</p>\n";
  h << "<table><tr><th>joint</th><th>identified</th><th>mean e/&sigma;</th><th>std e/&sigma;</th>"
       "<th>coverage 95&nbsp;%</th><th>RMS error (rad)</th><th>RMS &sigma; (rad)</th></tr>\n";
  for (const JointStatistics& j : summary.joints) {
    h << "<tr><td>" << j.joint << "</td><td>" << j.trials_identified << " of " << summary.solved << "</td>";
    if (j.trials_identified > 0) {
      h << "<td>" << number(j.error_over_sigma_mean) << "</td><td>" << number(j.error_over_sigma_std) << "</td><td>"
        << number(100 * j.coverage_95) << "&nbsp;%</td><td>" << number(j.rms_error_rad) << "</td><td>"
        << number(j.rms_sigma_rad) << "</td>";
    } else {
      h << "<td colspan=\"5\">not identifiable</td>";
    }
    h << "</tr>\n";
  }
  h << "</table>\n";
  for (const JointStatistics& j : summary.joints) {
    if (j.trials_identified < 2) continue;
    ChartOptions chart;
    chart.title = "joint " + std::to_string(j.joint) + ": error / reported sigma";
    chart.x_label = "error / sigma";
    chart.y_label = "trials";
    h << "<h2>Joint " << j.joint << "</h2>\n"
      << svg_histogram(j.error_over_sigma, std::clamp(j.trials_identified / 10, 5, 40), chart) << "\n";
  }
  int failures = 0;
  for (const TrialResult& r : summary.trials) failures += r.solved ? 0 : 1;
  if (failures) {
    h << "<h2>Trials not solved</h2>\n<ul>";
    for (const TrialResult& r : summary.trials)
      if (!r.solved) h << "<li>trial " << r.trial + 1 << ": " << html_escape(r.failure) << "</li>";
    h << "</ul>\n";
  }
  h << "</body></html>\n";
  return h.str();
}

}  // namespace pointcal::app
