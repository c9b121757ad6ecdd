// The start of the solve from the chain geometry (issue 15, item 5), against
// the generator's truth (tests/aligned_poses.hpp): the closed-form fixture
// pose on exact records, the original 2 + 2 protocol (two poses on each of
// the lines of targets A = [PSD1, PSD2] and B = [PSD2, PSD1], no fixture
// estimate) solved by both methods, and several starts reaching one minimum.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>

#include "aligned_poses.hpp"
#include "solver_problems.hpp"
#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/paper_method.hpp"
#include "two_plus_two.hpp"

using namespace pointcal;
using pointcal::test::TrueWorld;

namespace {

double rotation_error_rad(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

/// Weights for problems of exact records (the solver needs a noise > 0).
const records::HardwareNoise kWeights{1e-5, 0.002};

/// The default cell at zero offsets, laser and PSDs exactly as drawn.
TrueWorld exact_world() {
  TrueWorld world = test::default_world(1);
  world.delta_rad.setZero();
  return world;
}

}  // namespace

TEST(SolverFixtureStart, ExactRecordsOfTargetsABAndPGiveTheTruePose) {
  const TrueWorld world = exact_world();
  const test::GeneratorNoise none{0.0, 0.0, 0.0};
  const auto specs = test::random_pose_specs(world.fixture, {4, 4, 8}, 3);
  auto problem = test::nominal_problem(world, test::aligned_records(world, specs, none, 4), none);
  problem.noise = kWeights;
  const auto candidates = solver::fixture_pose_candidates(problem);
  ASSERT_EQ(candidates.size(), 1u);
  EXPECT_LT((candidates[0].translation() - world.T_base_fixture.translation()).norm(), 1e-9);
  EXPECT_LT(rotation_error_rad(candidates[0], world.T_base_fixture), 1e-9);
}

TEST(SolverFixtureStart, ExactTwoPlusTwoOnTheVFixtureFixesAllButTheSlideAlongItsParallelLines) {
  // A and B both come straight down (fixture -z) on the V fixture: the
  // orientation comes from the vector between the two lines; sliding the
  // fixture along them keeps every reading, so only the other two
  // components of the position are the truth's.
  const TrueWorld world = exact_world();
  const test::GeneratorNoise none{0.0, 0.0, 0.0};
  auto problem = test::nominal_problem(world, test::two_plus_two_records(world, none, 5), none);
  problem.noise = kWeights;
  ASSERT_EQ(problem.records.size(), 4u);
  const auto candidates = solver::fixture_pose_candidates(problem);
  ASSERT_EQ(candidates.size(), 1u);
  EXPECT_LT(rotation_error_rad(candidates[0], world.T_base_fixture), 1e-9);
  const Eigen::Vector3d slide = world.T_base_fixture.linear() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d d = candidates[0].translation() - world.T_base_fixture.translation();
  EXPECT_LT((d - d.dot(slide) * slide).norm(), 1e-9);
}

TEST(SolverFixtureStart, ExactTwoPlusTwoOnASkewFixtureGivesTheWholePose) {
  // PSD2 turned 8 deg about the fixture x axis: B's line is no longer
  // parallel to A's, and the two lines fix the whole pose.
  TrueWorld world = exact_world();
  world.fixture = test::skew_dual_psd_fixture();
  const test::GeneratorNoise none{0.0, 0.0, 0.0};
  auto problem = test::nominal_problem(world, test::two_plus_two_records(world, none, 6), none);
  problem.fixture = world.fixture;
  problem.noise = kWeights;
  const auto candidates = solver::fixture_pose_candidates(problem);
  ASSERT_EQ(candidates.size(), 1u);
  EXPECT_LT((candidates[0].translation() - world.T_base_fixture.translation()).norm(), 1e-9);
  EXPECT_LT(rotation_error_rad(candidates[0], world.T_base_fixture), 1e-9);
}

TEST(SolverFixtureStart, OneTwoPsdTargetLeavesTheRotationAboutItsBeamFree) {
  const TrueWorld world = exact_world();
  const test::GeneratorNoise none{0.0, 0.0, 0.0};
  const auto specs = test::random_pose_specs(world.fixture, {3, 0, 0}, 7);
  auto problem = test::nominal_problem(world, test::aligned_records(world, specs, none, 8), none);
  problem.noise = kWeights;
  const auto candidates = solver::fixture_pose_candidates(problem);
  ASSERT_EQ(candidates.size(), 12u);
  // Each maps A's incoming direction (fixture -z) onto the beam; the truth is
  // one of the ring's rotations about it, within half a step (15 deg).
  const Eigen::Vector3d beam = world.T_base_fixture.linear() * -Eigen::Vector3d::UnitZ();
  double nearest = M_PI;
  for (const auto& T : candidates) {
    EXPECT_LT((T.linear() * -Eigen::Vector3d::UnitZ() - beam).norm(), 1e-9);
    nearest = std::min(nearest, rotation_error_rad(T, world.T_base_fixture));
  }
  EXPECT_LE(nearest, M_PI / 12 + 1e-9);
}

TEST(SolverFixtureStart, NoRecordLightingChainZeroGivesNoCandidate) {
  const TrueWorld world = exact_world();
  const test::GeneratorNoise none{0.0, 0.0, 0.0};
  auto records = test::two_plus_two_records(world, none, 9);
  for (auto& r : records) r.psd.erase(world.fixture.targets[world.fixture.target_index(r.target)].chain[0]);
  auto problem = test::nominal_problem(world, records, none);
  problem.noise = kWeights;
  EXPECT_TRUE(solver::fixture_pose_candidates(problem).empty());
}

TEST(SolverFixtureStart, TwoPlusTwoRecoversOffsetsWithinThreeSigmaOver100Seeds) {
  // The original protocol, 4 records, no fixture estimate; laser mount and
  // PSDs exact (4 records cannot free them); the skew fixture, whose A and B
  // lines are not parallel (on the V fixture 2 + 2 is singular). 5 offsets x 100 seeds: a normal
  // err/sigma is within 3 in 99.73 % (at most 5 of 500 outside fails with
  // probability 0.2 %) and its std is 1 within 0.1 (about 3 of its standard errors).
  const test::GeneratorNoise noise;
  std::vector<double> z;
  int iterations = 0, trials = 0;
  double seconds = 0;
  for (unsigned seed = 1; seed <= 100; ++seed) {
    const TrueWorld world = test::two_plus_two_world(seed);
    const auto problem = test::two_plus_two_problem(world, noise, seed + 500);
    const auto t0 = std::chrono::steady_clock::now();
    const solver::CalibrationResult r = solver::calibrate(problem);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(r.converged) << "seed " << seed << ": " << r.status;
    EXPECT_FALSE(r.identifiable[0]) << "delta_1 is a gauge with the fixture yaw";
    iterations += r.iterations;
    ++trials;
    for (int i = 1; i < 6; ++i) {
      ASSERT_TRUE(r.offsets_sigma_rad[i].has_value()) << "seed " << seed << " joint " << i + 1 << ": " << r.identifiability[i];
      z.push_back((r.offsets_rad[i] - world.delta_rad[i]) / *r.offsets_sigma_rad[i]);
    }
  }
  const double within = static_cast<double>(std::count_if(z.begin(), z.end(), [](double v) { return std::abs(v) < 3; })) /
                        static_cast<double>(z.size());
  double mean = 0, var = 0;
  for (double v : z) mean += v / static_cast<double>(z.size());
  for (double v : z) var += (v - mean) * (v - mean) / static_cast<double>(z.size() - 1);
  std::cout << "2 + 2 over " << trials << " seeds: |err|/sigma < 3 in " << 100 * within << " %, std err/sigma "
            << std::sqrt(var) << ", mean " << mean << ", iterations " << static_cast<double>(iterations) / trials
            << " per solve, " << 1e3 * seconds / trials << " ms per solve\n";
  EXPECT_GE(within, 0.99);
  EXPECT_NEAR(std::sqrt(var), 1.0, 0.1);
}

TEST(SolverFixtureStart, TwoPlusTwoFromTheChainGeometryAgainstAGivenEstimate) {
  // The same records from the closed-form start and from the true pose given
  // as the estimate: the same solution, and the time of each in the same run.
  const test::GeneratorNoise noise;
  double with_start = 0, with_estimate = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const TrueWorld world = test::two_plus_two_world(seed);
    auto problem = test::two_plus_two_problem(world, noise, seed + 500);
    auto t0 = std::chrono::steady_clock::now();
    const solver::CalibrationResult a = solver::calibrate(problem);
    with_start += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    problem.T_base_fixture_guess = world.T_base_fixture;
    t0 = std::chrono::steady_clock::now();
    const solver::CalibrationResult b = solver::calibrate(problem);
    with_estimate += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(a.converged && b.converged);
    for (int i = 1; i < 6; ++i) EXPECT_NEAR(a.offsets_rad[i], b.offsets_rad[i], 1e-3 * *a.offsets_sigma_rad[i]) << seed;
  }
  std::cout << "2 + 2: " << 1e3 * with_start / 20 << " ms per solve from the chain geometry, " << 1e3 * with_estimate / 20
            << " ms with the true pose as the estimate (and the candidates), ratio " << with_start / with_estimate << "\n";
}

TEST(SolverFixtureStart, PaperMethodSolvesTwoPlusTwoAndAgreesWithTheFullModelOnExactRecords) {
  const test::GeneratorNoise none{0.0, 0.0, 0.0};
  for (unsigned seed : {2u, 3u, 4u}) {
    const TrueWorld world = test::two_plus_two_world(seed);
    auto problem = test::two_plus_two_problem(world, none, seed + 500);
    problem.noise = kWeights;
    const solver::CalibrationResult full = solver::calibrate(problem);
    const solver::CalibrationResult paper = solver::calibrate_paper(problem);
    ASSERT_TRUE(full.converged) << full.status;
    ASSERT_TRUE(paper.converged) << paper.status;
    for (int i = 1; i < 6; ++i) {
      EXPECT_NEAR(full.offsets_rad[i], world.delta_rad[i], 1e-9) << "seed " << seed << " joint " << i + 1;
      EXPECT_NEAR(paper.offsets_rad[i], full.offsets_rad[i], 1e-9) << "seed " << seed << " joint " << i + 1;
    }
    // delta_1 is the paper method's null direction too (a turn of the whole
    // arm about the base axis moves every line alike): not identifiable.
    EXPECT_FALSE(paper.identifiable[0]);
  }
}

TEST(SolverFixtureStart, StartsFromEveryCandidateAndAWrongEstimateReachOneMinimumWithoutAWarning) {
  // A normal dataset (A, B and P) with a deliberately wrong estimate (the
  // fixture turned half a turn about its z axis, PSD1 where PSD2 is): that
  // start reaches another fixture minimum, the closed-form one wins, and the
  // result is the one without the estimate; starts near the truth agree.
  const TrueWorld world = test::default_world(21);
  const test::GeneratorNoise noise;
  const auto specs = test::random_pose_specs(world.fixture, {4, 4, 12}, 22);
  auto problem = test::nominal_problem(world, test::aligned_records(world, specs, noise, 23), noise);
  const solver::CalibrationResult reference = solver::calibrate(problem);
  ASSERT_TRUE(reference.converged) << reference.status;
  const auto has_warning = [](const solver::CalibrationResult& r) {
    return std::any_of(r.warnings.begin(), r.warnings.end(),
                       [](const std::string& w) { return w.find("second minimum") != std::string::npos; });
  };
  EXPECT_FALSE(has_warning(reference));
  std::vector<Eigen::Isometry3d> estimates;
  estimates.push_back(world.T_base_fixture * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()));
  for (int k = 0; k < 4; ++k) {
    Eigen::Isometry3d T = world.T_base_fixture;
    T.translation() += 10.0 * Eigen::Vector3d(std::cos(k), std::sin(k), 0.5);
    T.linear() = Eigen::AngleAxisd(0.1, Eigen::Vector3d(1, k, 2).normalized()).toRotationMatrix() * T.linear();
    estimates.push_back(T);
  }
  for (const auto& T : estimates) {
    problem.T_base_fixture_guess = T;
    const solver::CalibrationResult r = solver::calibrate(problem);
    ASSERT_TRUE(r.converged) << r.status;
    EXPECT_FALSE(has_warning(r));
    EXPECT_NEAR(r.chi2, reference.chi2, 1e-6 * reference.chi2);
    for (int i = 1; i < 6; ++i) EXPECT_NEAR(r.offsets_rad[i], reference.offsets_rad[i], 1e-3 * *reference.offsets_sigma_rad[i]);
  }
}
