// The full model against the generator's ground truth (tests/support/aligned_poses.hpp):
// recovery within 3 sigma, delta_1 found to be a gauge, convergence from a
// poor start, bounds and the robust loss.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "aligned_poses.hpp"
#include "solver_problems.hpp"
#include "pointcal/solver/calibration.hpp"

using namespace pointcal;
using pointcal::test::TrueWorld;

namespace {
solver::CalibrationProblem problem_of(const TrueWorld& world, std::vector<records::Record> records,
                                      const test::GeneratorNoise& noise) {
  return test::nominal_problem(world, std::move(records), noise);
}

Eigen::Isometry3d off_by(const Eigen::Isometry3d& T, double mm, double rad) {
  Eigen::Isometry3d out = T;
  out.translation() += mm * Eigen::Vector3d(1, -1, 1).normalized();
  out.linear() = Eigen::AngleAxisd(rad, Eigen::Vector3d(0.3, -0.5, 1).normalized()).toRotationMatrix() * T.linear();
  return out;
}
}  // namespace

TEST(SolverCalibration, RecoversOffsetsWithinThreeSigmaAndFindsTheDelta1Gauge) {
  const TrueWorld world = test::default_world(11);
  const test::GeneratorNoise noise;
  const auto specs = test::random_pose_specs(world.fixture, {12, 12, 8}, 5);
  solver::CalibrationProblem problem = problem_of(world, test::aligned_records(world, specs, noise, 6), noise);
  problem.T_base_fixture_guess = off_by(world.T_base_fixture, 2.0, 0.01);
  const solver::CalibrationResult r = solver::calibrate(problem);
  ASSERT_TRUE(r.converged) << r.status;
  EXPECT_FALSE(r.identifiable[0]);
  EXPECT_FALSE(r.offsets_sigma_rad[0].has_value());
  ASSERT_EQ(r.gauges.size(), 1u);
  EXPECT_EQ(r.gauges[0], "delta_1");
  EXPECT_NE(r.identifiability[0].find("T_base_fixture"), std::string::npos) << r.identifiability[0];
  for (int i = 1; i < 6; ++i) {
    ASSERT_TRUE(r.identifiable[i]) << i << ": " << r.identifiability[i];
    ASSERT_TRUE(r.offsets_sigma_rad[i]);
    const double z = (r.offsets_rad[i] - world.delta_rad[i]) / *r.offsets_sigma_rad[i];
    EXPECT_LT(std::abs(z), 3.0) << "delta_" << i + 1 << " error " << r.offsets_rad[i] - world.delta_rad[i]
                                << " sigma " << *r.offsets_sigma_rad[i];
    std::cout << "delta_" << i + 1 << ": error/sigma " << z << ", sigma " << *r.offsets_sigma_rad[i] * 1e6 << " urad\n";
  }
  std::cout << "condition " << r.condition_number << ", reduced chi2 " << r.reduced_chi2 << ", rms "
            << r.residual_rms_mm * 1e3 << " um, iterations " << r.iterations << "\n";
  for (const auto& w : r.warnings) std::cout << "warning: " << w << "\n";
  EXPECT_NEAR(r.reduced_chi2, 1.0, 0.5);
  EXPECT_LT(r.residual_rms_mm, 0.05);
}

TEST(SolverCalibration, ConvergesFromZeroOffsetsAndAFixtureOff20mmAnd10Degrees) {
  const TrueWorld world = test::default_world(12);
  const test::GeneratorNoise noise;
  const auto specs = test::random_pose_specs(world.fixture, {10, 10, 8}, 7);
  solver::CalibrationProblem problem = problem_of(world, test::aligned_records(world, specs, noise, 8), noise);
  problem.T_base_fixture_guess = off_by(world.T_base_fixture, 20.0, 10.0 * M_PI / 180);
  const solver::CalibrationResult r = solver::calibrate(problem);
  ASSERT_TRUE(r.converged) << r.status;
  for (int i = 1; i < 6; ++i) {
    ASSERT_TRUE(r.offsets_sigma_rad[i]);
    EXPECT_LT(std::abs(r.offsets_rad[i] - world.delta_rad[i]), 3 * *r.offsets_sigma_rad[i]) << i;
  }
  // delta_1 is a gauge: the fixture pose absorbs it, so compare the invariant
  // T_base_fixture rotated back by the true delta_1 about the base axis.
  const Eigen::Isometry3d expected =
      Eigen::Isometry3d(Eigen::AngleAxisd(-world.delta_rad[0], Eigen::Vector3d::UnitZ())) * world.T_base_fixture;
  EXPECT_LT((r.T_base_fixture.translation() - expected.translation()).norm(), 0.05);
}

TEST(SolverCalibration, ClosedFormStartWithoutAFixtureEstimate) {
  const TrueWorld world = test::default_world(13);
  const test::GeneratorNoise noise;
  const auto specs = test::random_pose_specs(world.fixture, {10, 10, 8}, 9);
  const solver::CalibrationProblem problem = problem_of(world, test::aligned_records(world, specs, noise, 10), noise);
  const auto candidates = solver::fixture_pose_candidates(problem);
  ASSERT_FALSE(candidates.empty());
  const solver::CalibrationResult r = solver::calibrate(problem);
  ASSERT_TRUE(r.converged) << r.status;
  for (int i = 1; i < 6; ++i)
    EXPECT_LT(std::abs(r.offsets_rad[i] - world.delta_rad[i]), 3 * r.offsets_sigma_rad[i].value_or(0)) << i;
}

TEST(SolverCalibration, RobustLossListsTheBadRecordAndStaysUnbiased) {
  const TrueWorld world = test::default_world(14);
  const test::GeneratorNoise noise;
  const auto specs = test::random_pose_specs(world.fixture, {10, 10, 8}, 11);
  auto records = test::aligned_records(world, specs, noise, 12);
  records[5].psd.begin()->second.x_mm += 0.4;  // a bumped record: 0.4 mm off
  solver::CalibrationProblem problem = problem_of(world, records, noise);
  problem.T_base_fixture_guess = world.T_base_fixture;
  solver::SolverOptions options;
  options.loss = solver::RobustLoss::cauchy;
  const solver::CalibrationResult r = solver::calibrate(problem, options);
  ASSERT_TRUE(r.converged) << r.status;
  // The bumped record is listed (a 4-dof record beyond 3 sigma by chance may be too).
  EXPECT_NE(std::find(r.downweighted_records.begin(), r.downweighted_records.end(), records[5].id),
            r.downweighted_records.end());
  EXPECT_LE(r.downweighted_records.size(), 3u);
  for (int i = 1; i < 6; ++i)
    EXPECT_LT(std::abs(r.offsets_rad[i] - world.delta_rad[i]), 3 * r.offsets_sigma_rad[i].value_or(0)) << i;
  // Without the loss the same record drags the estimate and chi^2 says so.
  const solver::CalibrationResult plain = solver::calibrate(problem);
  EXPECT_GT(plain.reduced_chi2, 5.0);
}

TEST(SolverCalibration, ActiveBoundIsAWarningAndNonConvergenceIsReported) {
  TrueWorld world = test::default_world(15);
  world.delta_rad[2] = 1.5e-3;
  const test::GeneratorNoise noise;
  const auto specs = test::random_pose_specs(world.fixture, {8, 8, 6}, 13);
  solver::CalibrationProblem problem = problem_of(world, test::aligned_records(world, specs, noise, 14), noise);
  problem.T_base_fixture_guess = world.T_base_fixture;
  solver::SolverOptions options;
  options.offset_bound_rad = 1e-3;
  const solver::CalibrationResult r = solver::calibrate(problem, options);
  EXPECT_NEAR(r.offsets_rad[2], 1e-3, 1e-9);
  bool warned = false;
  for (const auto& w : r.warnings) warned |= w.find("delta_3 ends on its bound") != std::string::npos;
  EXPECT_TRUE(warned);
  options = {};
  options.max_iterations = 1;
  const solver::CalibrationResult stopped = solver::calibrate(problem, options);
  EXPECT_FALSE(stopped.converged);
  EXPECT_NE(stopped.status.find("not converged"), std::string::npos) << stopped.status;
}

TEST(SolverCalibration, BadRecordsAreNamed) {
  const TrueWorld world = test::default_world(16);
  auto records = test::aligned_records(world, test::random_pose_specs(world.fixture, {2, 0, 0}, 1), {}, 1);
  records[1].target = "Z";
  solver::CalibrationProblem problem = problem_of(world, records, {});
  try {
    solver::calibrate(problem);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("record 1"), std::string::npos) << e.what();
  }
  records[1].target = "A";
  records[1].joints.resize(5);
  problem.records = records;
  EXPECT_THROW(solver::calibrate(problem), std::invalid_argument);
}

TEST(SolverCalibration, APsdFrameThatIsNotRigidIsRefusedByName) {
  // Built in code (the file readers make frames rigid): a PSD frame scaled
  // by 1 %, or mirrored, would be traced with a wrong inverse and give
  // wrong crossings; the solver names the PSD instead.
  const TrueWorld world = test::default_world(17);
  const auto records = test::aligned_records(world, test::random_pose_specs(world.fixture, {2, 2, 0}, 2), {}, 2);
  for (const double scale : {1.01, -1.0}) {
    solver::CalibrationProblem problem = problem_of(world, records, {});
    problem.fixture.psds[1].T_fixture_psd.linear().col(0) *= scale;
    try {
      solver::calibrate(problem);
      FAIL() << "no exception for a column scaled by " << scale;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("'" + problem.fixture.psds[1].id + "'"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("rigid"), std::string::npos) << e.what();
    }
  }
  // The rigid frames of the same problem are solved.
  EXPECT_TRUE(solver::calibrate(problem_of(world, records, {})).converged);
}
