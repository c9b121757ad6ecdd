// The seed paper's baseline: on its own protocol (two poses on each of two
// lines) it is ill-conditioned and says so; on richer data it converges and
// its conditioning is reported next to the full model's.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "aligned_poses.hpp"
#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/paper_method.hpp"

using namespace pointcal;

namespace {
solver::CalibrationProblem problem_of(const test::TrueWorld& world, const std::vector<test::PoseSpec>& specs) {
  solver::CalibrationProblem p;
  p.robot = world.robot;
  p.laser = test::default_laser();
  p.fixture = test::dual_psd_fixture();
  p.records = test::aligned_records(world, specs, {}, 3);
  p.T_base_fixture_guess = world.T_base_fixture;
  return p;
}
}  // namespace

TEST(SolverPaper, OriginalProtocolTwoPosesOnEachOfTwoLinesIsIllConditioned) {
  const test::TrueWorld world = test::default_world(31);
  // Records 1-2 on target A's line, 3-4 on one line through PSD1 (target P, one direction).
  const Eigen::Vector3d d(0.3, 0.1, -1.0);
  const std::vector<test::PoseSpec> specs = {{"A", 120, 0.2, {}}, {"A", 220, -0.6, {}}, {"P", 130, 0.4, d}, {"P", 210, -0.3, d}};
  const solver::CalibrationResult r = solver::calibrate_paper(problem_of(world, specs));
  std::cout << "paper method, 2+2 poses: condition number " << r.condition_number << ", singular values "
            << r.singular_values.transpose() << "\n";
  EXPECT_GT(r.condition_number, 1e4);
  bool said = false;
  for (const auto& w : r.warnings) said |= w.find("ill-conditioned") != std::string::npos;
  EXPECT_TRUE(said);
  int unidentified = 0;
  for (bool b : r.identifiable) unidentified += !b;
  EXPECT_GE(unidentified, 2);
}

TEST(SolverPaper, RicherDataConvergesAndReportsItsConditioning) {
  const test::TrueWorld world = test::default_world(32);
  const auto specs = test::random_pose_specs(world.fixture, {12, 12, 8}, 4);
  const solver::CalibrationProblem problem = problem_of(world, specs);
  const solver::CalibrationResult paper = solver::calibrate_paper(problem);
  const solver::CalibrationResult full = solver::calibrate(problem);
  ASSERT_TRUE(paper.converged) << paper.status;
  ASSERT_TRUE(full.converged) << full.status;
  std::cout << "condition numbers: paper " << paper.condition_number << ", full " << full.condition_number << "\n";
  std::cout << "errors (urad) paper / full:";
  for (int i = 0; i < 6; ++i)
    std::cout << " " << (paper.offsets_rad[i] - world.delta_rad[i]) * 1e6 << "/" << (full.offsets_rad[i] - world.delta_rad[i]) * 1e6;
  std::cout << "\n";
  // Both see delta_1 as undetermined (a rotation of all lines about the base axis).
  EXPECT_FALSE(paper.identifiable[0]);
  EXPECT_FALSE(full.identifiable[0]);
  // B's lines meet at PSD2, A's and P's at PSD1: A-B and B-P pairs are not paired, and said.
  bool said = false;
  for (const auto& w : paper.warnings) said |= w.find("not paired") != std::string::npos;
  EXPECT_TRUE(said);
  // With no noise model it is still a consistent estimator here: near the truth on joints 2-6.
  for (int i = 1; i < 6; ++i) EXPECT_LT(std::abs(paper.offsets_rad[i] - world.delta_rad[i]), 2e-3) << i;
}
