// Predicted uncertainty against calibrate's own covariance (a second
// implementation: ceres::Covariance at the solution of noiseless records),
// and the greedy choice against random choices of the same size.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "aligned_poses.hpp"
#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/observability.hpp"

using namespace pointcal;

namespace {
solver::SolverOptions job_like() {
  solver::SolverOptions o;
  o.free_laser_mount = true;
  o.free_psd_geometry = true;
  return o;
}

solver::CalibrationProblem noiseless_problem(const std::vector<int>& per_target, unsigned seed) {
  test::TrueWorld world = test::default_world(seed);
  world.delta_rad.setZero();  // the prediction linearises at zero offsets and the drawn geometry
  test::GeneratorNoise noise;
  const auto specs = test::random_pose_specs(world.fixture, per_target, seed);
  solver::CalibrationProblem p;
  p.robot = world.robot;
  p.laser = test::default_laser();
  p.fixture = test::dual_psd_fixture();
  test::GeneratorNoise zero;
  zero.joint_rad = 0;
  zero.psd_mm = 0;
  p.records = test::aligned_records(world, specs, zero, seed + 1);
  p.noise = records::HardwareNoise{noise.joint_rad, noise.psd_mm};  // the noise the weights assume
  p.T_base_fixture_guess = world.T_base_fixture;
  return p;
}

// log det of the predicted covariance of the parameters whose labels start with one of `prefixes`.
double log_det_of(const solver::PredictedUncertainty& p, const std::vector<std::string>& prefixes) {
  std::vector<Eigen::Index> idx;
  for (std::size_t k = 0; k < p.labels.size(); ++k)
    for (const std::string& prefix : prefixes)
      if (p.labels[k].rfind(prefix, 0) == 0) idx.push_back(static_cast<Eigen::Index>(k));
  Eigen::MatrixXd block(static_cast<Eigen::Index>(idx.size()), static_cast<Eigen::Index>(idx.size()));
  for (std::size_t a = 0; a < idx.size(); ++a)
    for (std::size_t b = 0; b < idx.size(); ++b) block(a, b) = p.covariance(idx[a], idx[b]);
  return std::log(block.determinant());
}

double log_det_offsets(const solver::PredictedUncertainty& p) { return log_det_of(p, {"delta_"}); }

// `candidates` with only the records at `indices`.
solver::CalibrationProblem records_subset(const solver::CalibrationProblem& candidates, const std::vector<int>& indices) {
  solver::CalibrationProblem subset = candidates;
  subset.records.clear();
  for (int c : indices) subset.records.push_back(candidates.records[static_cast<std::size_t>(c)]);
  return subset;
}

// `take` records at random from each of the three targets' `pool` candidates (stored target by target).
solver::CalibrationProblem random_choice(const solver::CalibrationProblem& candidates, int pool, int take, std::mt19937& rng) {
  std::vector<int> chosen;
  for (int t = 0; t < 3; ++t) {
    std::vector<int> indices(static_cast<std::size_t>(pool));
    for (int k = 0; k < pool; ++k) indices[static_cast<std::size_t>(k)] = pool * t + k;
    std::shuffle(indices.begin(), indices.end(), rng);
    chosen.insert(chosen.end(), indices.begin(), indices.begin() + take);
  }
  return records_subset(candidates, chosen);
}
}  // namespace

TEST(SolverObservability, PredictionMatchesCalibratesCovarianceOnNoiselessRecords) {
  for (const auto& options : {solver::SolverOptions{}, job_like()}) {
    const solver::CalibrationProblem problem = noiseless_problem({8, 8, 6}, 31);
    const solver::PredictedUncertainty predicted = solver::predict_uncertainty(problem, options);
    const solver::CalibrationResult solved = solver::calibrate(problem, options);
    ASSERT_TRUE(solved.converged) << solved.status;
    EXPECT_EQ(predicted.gauges, solved.gauges);
    for (int j = 0; j < 6; ++j) {
      const auto k = static_cast<std::size_t>(j);
      ASSERT_EQ(predicted.offset_sigma_rad[k].has_value(), solved.offsets_sigma_rad[k].has_value()) << "joint " << j + 1;
      if (!predicted.offset_sigma_rad[k]) continue;
      EXPECT_NEAR(*predicted.offset_sigma_rad[k], *solved.offsets_sigma_rad[k], 1e-3 * *solved.offsets_sigma_rad[k])
          << "joint " << j + 1;
    }
    EXPECT_NEAR(predicted.condition_number, solved.condition_number, 1e-3 * solved.condition_number);
  }
}

// The priors on the fixture pose and the offsets (the servo refinement's)
// enter the prediction as they enter the solve: every free parameter's
// sigma, the fixture rotation's included (a prior stated per rotation-vector
// radian, a column in the quaternion manifold's tangent), equals calibrate's
// covariance, and the priors are strong enough to matter.
TEST(SolverObservability, PredictionKnowsTheFixtureAndOffsetPriors) {
  solver::CalibrationProblem problem = noiseless_problem({4, 4, 3}, 32);
  const solver::PredictedUncertainty without = solver::predict_uncertainty(problem, job_like());
  problem.fixture_prior = solver::FixturePosePrior{0.02, 5e-5};
  problem.offset_prior_rad = 2e-5;
  const solver::PredictedUncertainty predicted = solver::predict_uncertainty(problem, job_like());
  const solver::CalibrationResult solved = solver::calibrate(problem, job_like());
  ASSERT_TRUE(solved.converged) << solved.status;
  ASSERT_EQ(predicted.labels, solved.parameter_names);
  ASSERT_EQ(predicted.labels, without.labels);
  int tightened = 0;
  for (std::size_t k = 0; k < predicted.labels.size(); ++k) {
    const double p = std::sqrt(predicted.covariance(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(k)));
    const double s = std::sqrt(solved.parameter_covariance(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(k)));
    EXPECT_NEAR(p, s, 1e-3 * s) << predicted.labels[k];
    const double w = std::sqrt(without.covariance(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(k)));
    if (p < 0.9 * w) ++tightened;
  }
  EXPECT_GE(tightened, 6) << "the priors should tighten the fixture pose and the offsets";
  EXPECT_NEAR(predicted.condition_number, solved.condition_number, 1e-3 * solved.condition_number);
}

TEST(SolverObservability, GreedyChoiceBeatsRandomChoicesOfTheSameSize) {
  const solver::CalibrationProblem candidates = noiseless_problem({20, 20, 20}, 41);
  const std::map<std::string, int> per_target{{"A", 4}, {"B", 4}, {"P", 4}};
  const auto selection = solver::select_by_observability(candidates, per_target, job_like());
  ASSERT_EQ(selection.chosen.size(), 12u);
  std::map<std::string, int> count;
  for (int c : selection.chosen) ++count[candidates.records[static_cast<std::size_t>(c)].target];
  EXPECT_EQ(count, per_target);
  const double greedy = log_det_offsets(selection.predicted);
  // The same prediction from the chosen records alone.
  EXPECT_NEAR(log_det_offsets(solver::predict_uncertainty(records_subset(candidates, selection.chosen), job_like())), greedy,
              1e-6);
  std::mt19937 rng(5);
  for (int trial = 0; trial < 10; ++trial) {
    const solver::CalibrationProblem random = random_choice(candidates, 20, 4, rng);
    EXPECT_LT(greedy, log_det_offsets(solver::predict_uncertainty(random, job_like()))) << "random choice " << trial;
  }
}

namespace {
solver::SolverOptions full_job_like() {
  solver::SolverOptions o = job_like();
  o.full_model = true;
  return o;
}

solver::CalibrationProblem with_link_priors(solver::CalibrationProblem p) {
  p.link_tolerance_mm = 1.0;
  p.link_tolerance_rad = 0.005;
  return p;
}

// log det of the covariance of the estimated parameters (offsets and origin errors).
double log_det_estimated(const solver::PredictedUncertainty& p) { return log_det_of(p, {"delta_", "origin_"}); }
}  // namespace

// `--model full`: before any pose is taken, the prediction holds what the
// solve will hold (same names) and predicts each origin error's sigma as the
// solve's covariance reports it on noiseless records.
TEST(SolverObservability, FullModelPredictionMatchesCalibrate) {
  const solver::CalibrationProblem problem = with_link_priors(noiseless_problem({12, 12, 10}, 51));
  const solver::PredictedUncertainty predicted = solver::predict_uncertainty(problem, full_job_like());
  const solver::CalibrationResult solved = solver::calibrate(problem, full_job_like());
  ASSERT_TRUE(solved.converged) << solved.status;
  EXPECT_EQ(predicted.gauges, solved.gauges);
  std::vector<std::string> held_solved;
  for (const auto& p : solved.link_parameters)
    if (p.held) held_solved.push_back(p.name);
  ASSERT_EQ(predicted.held.size(), held_solved.size());
  for (std::size_t k = 0; k < held_solved.size(); ++k)
    EXPECT_EQ(predicted.held[k].rfind(held_solved[k] + " (null direction", 0), 0u) << predicted.held[k];
  int compared = 0;
  for (const auto& p : solved.link_parameters) {
    if (p.held || !p.sigma) continue;
    const auto at = std::find(predicted.labels.begin(), predicted.labels.end(), p.name);
    ASSERT_NE(at, predicted.labels.end()) << p.name;
    const auto k = static_cast<Eigen::Index>(at - predicted.labels.begin());
    EXPECT_NEAR(std::sqrt(predicted.covariance(k, k)), *p.sigma, 1e-3 * *p.sigma) << p.name;
    ++compared;
  }
  EXPECT_GE(compared, 10);
  for (int j = 0; j < 6; ++j) {
    const auto k = static_cast<std::size_t>(j);
    ASSERT_EQ(predicted.offset_sigma_rad[k].has_value(), solved.offsets_sigma_rad[k].has_value()) << "joint " << j + 1;
    if (predicted.offset_sigma_rad[k])
      EXPECT_NEAR(*predicted.offset_sigma_rad[k], *solved.offsets_sigma_rad[k], 1e-3 * *solved.offsets_sigma_rad[k]);
  }
}

// Poses chosen for the full model determine the origin errors better than
// poses chosen for the offsets alone (the same candidates and counts),
// judged by the full model's predicted covariance of what it estimates.
TEST(SolverObservability, FullModelChoiceDeterminesTheOriginErrorsBetter) {
  const solver::CalibrationProblem candidates = with_link_priors(noiseless_problem({30, 30, 30}, 61));
  const std::map<std::string, int> per_target{{"A", 8}, {"B", 8}, {"P", 8}};
  const auto for_full = solver::select_by_observability(candidates, per_target, full_job_like());
  const auto for_offsets = solver::select_by_observability(candidates, per_target, job_like());
  ASSERT_EQ(for_full.chosen.size(), 24u);
  const solver::PredictedUncertainty offsets_choice_full =
      solver::predict_uncertainty(records_subset(candidates, for_offsets.chosen), full_job_like());
  const double full = log_det_estimated(for_full.predicted), offsets = log_det_estimated(offsets_choice_full);
  std::printf("log det of the estimated parameters' covariance: chosen for the full model %.2f, for the offsets %.2f; "
              "held %zu and %zu\n", full, offsets, for_full.predicted.held.size(), offsets_choice_full.held.size());
  ASSERT_EQ(for_full.predicted.labels, offsets_choice_full.labels);  // the same parameters held: comparable
  EXPECT_LT(full, offsets);
  // And better than choices at random of the same counts.
  std::mt19937 rng(7);
  for (int trial = 0; trial < 10; ++trial) {
    const double r = log_det_estimated(solver::predict_uncertainty(random_choice(candidates, 30, 8, rng), full_job_like()));
    std::printf("  random choice %d: %.2f\n", trial, r);
    EXPECT_LT(full, r) << "random choice " << trial;
  }
}
