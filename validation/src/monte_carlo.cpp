#include "pointcal/validation/monte_carlo.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <optional>
#include <random>
#include <stdexcept>
#include <thread>

#include "pointcal/servo/pose_planner.hpp"
#include "pointcal/servo/session.hpp"
#include "pointcal/sim/world.hpp"
#include "pointcal/solver/verdict.hpp"
#include "pointcal/validation/truth_aligned.hpp"
#include "seeds.hpp"

namespace pointcal::validation {
namespace {

constexpr double kZ95 = 1.959963984540054;  // two-sided 95 % quantile of the standard normal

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

// A record sink that keeps everything in memory (the --session path).
class MemorySink : public servo::RecordSink {
 public:
  void append(const records::Record& record) override { records.push_back(record); }
  void append_frame(const cv::Mat&, records::CameraFrame) override {}
  std::string save_record_image(const cv::Mat&, int) override { return {}; }
  std::vector<records::Record> records;
};

}  // namespace

solver::CalibrationProblem trial_problem(const sim::Scenario& scenario, const TrialSetup& setup,
                                         std::vector<records::Record> records) {
  solver::CalibrationProblem p;
  p.robot = scenario.robot;
  p.laser = scenario.laser;
  p.fixture = scenario.fixture;
  p.records = std::move(records);
  p.noise = scenario.noise;
  if (setup.solver.full_model) {
    p.link_tolerance_mm = setup.link_tolerance_mm;
    p.link_tolerance_rad = setup.link_tolerance_rad;
  }
  return p;
}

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

SigmaCheck sigma_check(const std::vector<double>& z) {
  SigmaCheck c;
  c.count = static_cast<int>(z.size());
  if (z.empty()) return c;
  double sum = 0, sum2 = 0;
  int inside_95 = 0, inside_3 = 0;
  for (std::size_t k = 0; k < z.size(); ++k) {
    if (!std::isfinite(z[k])) throw std::invalid_argument("sigma_check: error / sigma " + std::to_string(k) + " is not finite");
    sum += z[k];
    sum2 += z[k] * z[k];
    inside_95 += std::abs(z[k]) <= kZ95;
    inside_3 += std::abs(z[k]) < 3.0;
    c.largest = std::max(c.largest, std::abs(z[k]));
  }
  const double n = static_cast<double>(z.size());
  c.mean = sum / n;
  double ss = 0;
  for (double v : z) ss += (v - c.mean) * (v - c.mean);
  c.std = z.size() > 1 ? std::sqrt(ss / (n - 1)) : 0.0;
  c.rms = std::sqrt(sum2 / n);
  c.coverage_95 = inside_95 / n;
  c.within_3 = inside_3 / n;
  return c;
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
  double sum_e2 = 0, sum_s2 = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double e = errors_rad[k], sigma = sigmas_rad[k];
    if (!std::isfinite(e) || !std::isfinite(sigma) || !(sigma > 0))
      throw std::invalid_argument("joint_statistics: joint " + std::to_string(joint) + ", trial " + std::to_string(k) +
                                  ": error and sigma must be finite and sigma > 0");
    s.error_over_sigma.push_back(e / sigma);
    sum_e2 += e * e;
    sum_s2 += sigma * sigma;
  }
  const SigmaCheck c = sigma_check(s.error_over_sigma);
  s.error_over_sigma_mean = c.mean;
  s.error_over_sigma_std = c.std;
  s.coverage_95 = c.coverage_95;
  s.rms_error_rad = std::sqrt(sum_e2 / static_cast<double>(n));
  s.rms_sigma_rad = std::sqrt(sum_s2 / static_cast<double>(n));
  return s;
}

TrialResult run_trial(const sim::Scenario& scenario, const TrialSetup& setup, const MonteCarloOptions& options,
                      int trial) {
  TrialResult r;
  r.trial = trial;
  r.seed = trial_seed(options.seed, trial);
  try {
    const TrialWorld w = draw_trial_world(scenario, options.ranges, r.seed);
    const sim::Scenario& s = w.scenario;
    r.true_offsets_rad = s.truth.joint_offsets_rad;
    const std::unique_ptr<sim::World> world = sim::make_world(s);
    const servo::SessionOptions& session = setup.session;
    const servo::CellModel model{s.robot, s.laser, s.camera, s.fixture};
    std::vector<records::Record> records;
    Eigen::Isometry3d start = w.T_base_fixture_estimate;  // the session's own estimate when it runs
    std::string skipped;
    if (options.session) {
      servo::Session runner(model, session);
      MemorySink sink;
      const servo::SessionSummary summary =
          runner.run(servo::Devices{world->arm(), world->psds(), world->camera(), world->laser()}, sink);
      if (!summary.fixture_found) throw std::runtime_error("the camera never found the fixture: " + summary.fixture_message);
      r.planned = summary.planned;
      records = std::move(sink.records);
      start = summary.T_base_fixture;
    } else {
      Eigen::VectorXd q_reference = s.session.view_joints.empty() ? world->readings() : s.session.view_joints.front();
      const servo::PosePlan plan = session.planner
                                       ? session.planner(model, w.T_base_fixture_estimate, q_reference)
                                       : servo::plan_poses(model, w.T_base_fixture_estimate, q_reference, session.plan);
      r.planned = static_cast<int>(plan.poses.size());
      records = truth_aligned_records(*world, plan, session, r.seed, skipped);
    }
    r.records = static_cast<int>(records.size());
    solver::CalibrationProblem problem = trial_problem(s, setup, std::move(records));
    problem.T_base_fixture_guess = start;
    const solver::CheckedCalibration checked = solver::calibrate_with_verdict(problem, setup.solver);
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

MonteCarloSummary run_monte_carlo(const sim::Scenario& scenario, const TrialSetup& setup,
                                  const MonteCarloOptions& options, const TrialCallback& progress) {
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
      TrialResult r = run_trial(scenario, setup, options, t);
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

}  // namespace pointcal::validation
