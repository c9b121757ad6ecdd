// The Monte Carlo of the reported sigma (validation/monte_carlo.hpp): the
// statistics against closed forms, the scenario's ranges, trials that do
// not depend on the number of threads, trials judged by the simulator's
// truth, and the trial's problem equal to the one `pointcal calibrate`
// builds from the dataset `pointcal simulate` writes.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pointcal/app/calibration_job.hpp"
#include "pointcal/app/monte_carlo_job.hpp"
#include "pointcal/app/simulation_job.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/servo/pose_planner.hpp"
#include "pointcal/sim/scenario.hpp"
#include "pointcal/sim/world.hpp"
#include "pointcal/solver/calibration.hpp"
#include "pointcal/validation/monte_carlo.hpp"
#include "pointcal/validation/truth_aligned.hpp"

using namespace pointcal;

namespace {

const std::string kScenario = POINTCAL_SOURCE_DIR "/data/scenarios/irb120-dual-psd.yaml";

}  // namespace

TEST(MonteCarloStatistics, MatchHandComputedValues) {
  // z = e / sigma = {1, -2, 3, 1}: mean 0.75, sample variance 12.75 / 3,
  // two of four within 1.96, RMS error sqrt((1 + 4 + 9 + 0.25) / 4).
  const auto s = validation::joint_statistics(3, {1.0, -2.0, 3.0, 0.5}, {1.0, 1.0, 1.0, 0.5});
  EXPECT_EQ(s.joint, 3);
  EXPECT_EQ(s.trials_identified, 4);
  EXPECT_DOUBLE_EQ(s.error_over_sigma_mean, 0.75);
  EXPECT_NEAR(s.error_over_sigma_std, std::sqrt(12.75 / 3.0), 1e-15);
  EXPECT_DOUBLE_EQ(s.coverage_95, 0.5);
  EXPECT_NEAR(s.rms_error_rad, std::sqrt(14.25 / 4.0), 1e-15);
  EXPECT_NEAR(s.rms_sigma_rad, std::sqrt(3.25 / 4.0), 1e-15);
}

TEST(MonteCarloStatistics, SigmaCheckMatchesHandComputedValues) {
  // z = {1, -2, 3, 1}: mean 0.75, sample variance 12.75 / 3, rms sqrt(15 / 4),
  // two within 1.96, three within 3 (|3| is not), largest 3.
  const validation::SigmaCheck c = validation::sigma_check({1.0, -2.0, 3.0, 1.0});
  EXPECT_EQ(c.count, 4);
  EXPECT_DOUBLE_EQ(c.mean, 0.75);
  EXPECT_NEAR(c.std, std::sqrt(12.75 / 3.0), 1e-15);
  EXPECT_NEAR(c.rms, std::sqrt(15.0 / 4.0), 1e-15);
  EXPECT_DOUBLE_EQ(c.coverage_95, 0.5);
  EXPECT_DOUBLE_EQ(c.within_3, 0.75);
  EXPECT_DOUBLE_EQ(c.largest, 3.0);
  EXPECT_EQ(validation::sigma_check({}).count, 0);
  EXPECT_THROW(validation::sigma_check({1.0, NAN}), std::invalid_argument);
}

TEST(MonteCarloStatistics, CoverageOfHonestSigmasIsThatOfTheNormal) {
  // Errors drawn with the sigma they report: coverage 0.95 +- 4 binomial
  // sigmas, std of e/sigma 1 +- 4 / sqrt(2N), mean 0 +- 4 / sqrt(N).
  const int n = 20000;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> scale(1e-6, 1e-4);
  std::vector<double> errors, sigmas;
  for (int k = 0; k < n; ++k) {
    const double sigma = scale(rng);
    sigmas.push_back(sigma);
    errors.push_back(sigma * unit(rng));
  }
  const auto s = validation::joint_statistics(2, errors, sigmas);
  EXPECT_NEAR(s.coverage_95, 0.95, 4 * std::sqrt(0.95 * 0.05 / n));
  EXPECT_NEAR(s.error_over_sigma_std, 1.0, 4 / std::sqrt(2.0 * n));
  EXPECT_NEAR(s.error_over_sigma_mean, 0.0, 4 / std::sqrt(1.0 * n));
  // Sigmas reported twice too small: the interval covers P(|z| < 0.98) = 0.6729.
  for (double& sigma : sigmas) sigma *= 0.5;
  const auto t = validation::joint_statistics(2, errors, sigmas);
  EXPECT_NEAR(t.coverage_95, std::erf(0.5 * 1.959963984540054 / std::sqrt(2.0)), 4 * std::sqrt(0.25 / n));
  EXPECT_NEAR(t.error_over_sigma_std, 2.0, 8 / std::sqrt(2.0 * n));
}

TEST(MonteCarloStatistics, RefusesMismatchedOrNonPositiveInput) {
  EXPECT_THROW(validation::joint_statistics(1, {1.0, 2.0}, {1.0}), std::invalid_argument);
  EXPECT_THROW(validation::joint_statistics(1, {1.0}, {0.0}), std::invalid_argument);
  EXPECT_THROW(validation::joint_statistics(1, {NAN}, {1.0}), std::invalid_argument);
}

TEST(MonteCarloRanges, ReadFromTheScenarioWithDefaults) {
  const auto none = validation::read_monte_carlo_ranges(datasets::YamlNode::from_string("format: x\n", "s.yaml"));
  EXPECT_FALSE(none.offset_range_rad.has_value());
  EXPECT_DOUBLE_EQ(none.fixture_translation_mm, 20.0);
  const auto given = validation::read_monte_carlo_ranges(
      datasets::YamlNode::from_string("montecarlo: {offset_range_rad: 0.004, fixture_yaw_rad: 0.2}\n", "s.yaml"));
  EXPECT_DOUBLE_EQ(*given.offset_range_rad, 0.004);
  EXPECT_DOUBLE_EQ(given.fixture_yaw_rad, 0.2);
  try {
    validation::read_monte_carlo_ranges(datasets::YamlNode::from_string("montecarlo: {fixture_tilt_rad: -1}\n", "s.yaml"));
    FAIL() << "a negative range was accepted";
  } catch (const datasets::FileError& e) {
    EXPECT_NE(std::string(e.what()).find("montecarlo.fixture_tilt_rad"), std::string::npos) << e.what();
  }
}

TEST(MonteCarlo, ResultsDoNotDependOnTheNumberOfJobs) {
  const sim::Scenario scenario = sim::load_scenario(kScenario);
  validation::MonteCarloOptions options;
  options.trials = 3;
  options.seed = 11;
  options.jobs = 1;
  const auto one = validation::run_monte_carlo(scenario, app::monte_carlo_setup(scenario), options);
  options.jobs = 2;
  const auto two = validation::run_monte_carlo(scenario, app::monte_carlo_setup(scenario), options);
  ASSERT_EQ(one.trials.size(), 3u);
  ASSERT_EQ(two.trials.size(), 3u);
  for (std::size_t t = 0; t < 3; ++t) {
    const auto &a = one.trials[t], &b = two.trials[t];
    ASSERT_TRUE(a.solved) << a.failure;
    ASSERT_TRUE(b.solved) << b.failure;
    EXPECT_EQ(a.seed, b.seed);
    EXPECT_EQ(a.records, b.records);
    for (Eigen::Index j = 0; j < a.offsets_rad.size(); ++j) {
      EXPECT_EQ(a.offsets_rad[j], b.offsets_rad[j]) << "trial " << t << " joint " << j + 1;
      // The covariance's SVD may round differently by the last bit with
      // another thread beside it; the trial itself is the same.
      const auto &sa = a.sigma_rad[static_cast<std::size_t>(j)], &sb = b.sigma_rad[static_cast<std::size_t>(j)];
      ASSERT_EQ(sa.has_value(), sb.has_value());
      if (sa) EXPECT_NEAR(*sa, *sb, 1e-12 * *sa) << "trial " << t << " joint " << j + 1;
    }
  }
  for (std::size_t j = 0; j < one.joints.size(); ++j)
    EXPECT_NEAR(one.joints[j].error_over_sigma_std, two.joints[j].error_over_sigma_std, 1e-9);
}

TEST(MonteCarlo, EachTrialDrawsNewOffsetsAndRecoversThemWithinItsSigma) {
  const sim::Scenario scenario = sim::load_scenario(kScenario);
  const validation::TrialSetup setup = app::monte_carlo_setup(scenario);
  validation::MonteCarloOptions options;
  options.seed = 5;
  const double range = scenario.truth.joint_offsets_rad.cwiseAbs().maxCoeff();  // the documented default
  const validation::TrialResult a = validation::run_trial(scenario, setup, options, 0),
                                  b = validation::run_trial(scenario, setup, options, 1);
  for (const auto* r : {&a, &b}) {
    ASSERT_TRUE(r->solved) << r->failure;
    EXPECT_GE(r->records, 24) << "most of the 32 planned poses give a record";
    EXPECT_LE(r->true_offsets_rad.cwiseAbs().maxCoeff(), range);
    EXPECT_FALSE(r->identifiable[0]) << "the fixture pose absorbs joint 1";
    for (int j = 1; j < 5; ++j) {
      ASSERT_TRUE(r->identifiable[static_cast<std::size_t>(j)]) << "joint " << j + 1;
      const double sigma = *r->sigma_rad[static_cast<std::size_t>(j)];
      EXPECT_LT(std::abs(r->offsets_rad[j] - r->true_offsets_rad[j]), 5 * sigma) << "joint " << j + 1;
    }
  }
  EXPECT_GT((a.true_offsets_rad - b.true_offsets_rad).norm(), 1e-4) << "each trial draws its own offsets";
}


TEST(MonteCarlo, TheTrialsProblemIsTheOneCalibrateBuildsFromTheSimulatedDataset) {
  // Records aligned on the truth of the scenario's own world, solved once
  // through the trial's problem and once through the calibration job's
  // (the dataset header `pointcal simulate` writes, problem_from_dataset):
  // the same numbers, for both models.
  const sim::Scenario scenario = sim::load_scenario(kScenario);
  const std::unique_ptr<sim::World> world = sim::make_world(scenario);
  const servo::SessionOptions session = app::session_options_from_scenario(scenario);
  const servo::CellModel model{scenario.robot, scenario.laser, scenario.camera, scenario.fixture};
  const servo::PosePlan plan =
      servo::plan_poses(model, scenario.truth.T_base_fixture, scenario.session.view_joints.front(), session.plan);
  std::string skipped;
  const std::vector<records::Record> records = validation::truth_aligned_records(*world, plan, session, 3, skipped);
  ASSERT_GE(records.size(), 20u) << skipped;
  datasets::Dataset dataset = app::dataset_header_of(scenario);
  dataset.records = records;
  for (const bool full : {false, true}) {
    app::CalibrationJobOptions job;
    job.solver.full_model = full;
    const validation::TrialSetup setup = app::monte_carlo_setup(scenario, job);
    const solver::CalibrationResult a = solver::calibrate(validation::trial_problem(scenario, setup, records), setup.solver);
    const solver::CalibrationResult b = solver::calibrate(app::problem_from_dataset(dataset, job), job.solver);
    ASSERT_TRUE(a.converged) << a.status;
    EXPECT_EQ(a.iterations, b.iterations) << (full ? "full" : "offsets");
    EXPECT_EQ(a.final_cost, b.final_cost) << (full ? "full" : "offsets");
    for (Eigen::Index j = 0; j < a.offsets_rad.size(); ++j)
      EXPECT_EQ(a.offsets_rad[j], b.offsets_rad[j]) << (full ? "full" : "offsets") << " joint " << j + 1;
    EXPECT_EQ(a.link_parameters.size(), b.link_parameters.size());
  }
}
