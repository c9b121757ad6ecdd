// Held-out evaluation: residuals under a given estimate against the
// generator's own ray trace of the true world, and k-fold validation.
#include <gtest/gtest.h>

#include "aligned_poses.hpp"
#include "pointcal/solver/cross_validation.hpp"

using namespace pointcal;

namespace {
solver::CalibrationProblem problem_of(const test::TrueWorld& world, std::vector<records::Record> records) {
  solver::CalibrationProblem p;
  p.robot = world.robot;
  p.laser = world.laser;
  p.fixture = world.fixture;
  p.records = std::move(records);
  return p;
}

solver::CalibrationResult estimate(const Eigen::VectorXd& offsets, const Eigen::Isometry3d& T_base_fixture) {
  solver::CalibrationResult r;
  r.offsets_rad = offsets;
  r.offsets_sigma_rad.assign(static_cast<std::size_t>(offsets.size()), std::nullopt);
  r.T_base_fixture = T_base_fixture;
  return r;
}
}  // namespace

TEST(EvaluateRecords, TrueEstimateLeavesNoResidualOnPerfectData) {
  const auto world = test::default_world(5);
  const auto specs = test::random_pose_specs(world.fixture, {4, 4, 3}, 9);
  const auto records = test::aligned_records(world, specs, {0.0, 0.0, 0.0}, 2);
  const auto problem = problem_of(world, records);
  const auto residuals = solver::evaluate_records(problem, estimate(world.delta_rad, world.T_base_fixture));
  ASSERT_EQ(residuals.size(), records.size());
  for (const auto& r : residuals) {
    ASSERT_TRUE(r.has_value());
    for (const auto& psd : *r) EXPECT_LT(psd.residual_mm.norm(), 1e-8) << psd.psd;
  }
}

TEST(EvaluateRecords, WrongOffsetMovesTheCrossingAsTheTrueWorldTraceSays) {
  const auto world = test::default_world(6);
  const auto specs = test::random_pose_specs(world.fixture, {3, 3, 2}, 4);
  std::vector<Eigen::VectorXd> theta;
  const auto records = test::aligned_records(world, specs, {0.0, 0.0, 0.0}, 3, &theta);
  const auto problem = problem_of(world, records);
  Eigen::VectorXd wrong = world.delta_rad;
  wrong[2] += 2e-4;
  const auto residuals = solver::evaluate_records(problem, estimate(wrong, world.T_base_fixture));
  for (std::size_t i = 0; i < records.size(); ++i) {
    const auto& target = world.fixture.targets[world.fixture.target_index(records[i].target)];
    Eigen::VectorXd shifted = theta[i];
    shifted[2] += 2e-4;
    std::vector<Eigen::Vector2d> crossings;
    ASSERT_EQ(test::true_crossings(world, target, shifted, crossings), static_cast<int>(target.chain.size()));
    ASSERT_TRUE(residuals[i].has_value());
    ASSERT_EQ(residuals[i]->size(), target.chain.size());
    for (std::size_t k = 0; k < target.chain.size(); ++k) {
      const auto& reading = records[i].psd.at(target.chain[k]);
      const Eigen::Vector2d expected = crossings[k] - Eigen::Vector2d(reading.x_mm, reading.y_mm);
      EXPECT_GT(expected.norm(), 1e-3);  // the change is visible at all
      EXPECT_LT(((*residuals[i])[k].residual_mm - expected).norm(), 1e-9);
    }
  }
}

TEST(CrossValidation, HeldOutResidualsAreOfTheNoiseLevelAndNotBelowInSample) {
  const auto world = test::default_world(8);
  const auto specs = test::random_pose_specs(world.fixture, {10, 10, 8}, 12);
  const auto records = test::aligned_records(world, specs, {1e-5, 0.002, 0.0}, 7);
  auto problem = problem_of(world, records);
  problem.noise = {1e-5, 0.002};
  problem.T_base_fixture_guess = world.T_base_fixture;
  const auto full = solver::calibrate(problem);
  ASSERT_TRUE(full.converged) << full.status;
  const auto cv = solver::cross_validate(problem, {}, 4, full.residual_rms_mm);
  EXPECT_EQ(cv.folds, 4);
  ASSERT_EQ(cv.records.size(), records.size());
  ASSERT_TRUE(cv.held_out_rms_mm.has_value());
  for (const auto& r : cv.records) EXPECT_TRUE(r.rms_mm.has_value()) << r.record_id;
  // A held-out record is predicted without its own noise being fitted, so it is
  // no better than in-sample, but with 28 records it is not much worse either.
  EXPECT_GT(*cv.held_out_rms_mm, 0.9 * full.residual_rms_mm);
  EXPECT_LT(*cv.held_out_rms_mm, 3.0 * full.residual_rms_mm);
  EXPECT_THROW(solver::cross_validate(problem, {}, 1, 0.0), std::invalid_argument);
}
