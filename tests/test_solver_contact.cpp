// The contact solve (`--model offsets`) against simulated truth
// (contact_simulation.hpp): gauges, recovery, and a Monte Carlo of sigma.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "contact_simulation.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/solver/contact_calibration.hpp"
#include "pointcal/validation/monte_carlo.hpp"

namespace {

using pointcal::solver::calibrate_contacts;

pointcal::kinematics::RobotModel panda() {
  return pointcal::datasets::load_robot_file(POINTCAL_SOURCE_DIR "/data/robots/panda-mdh.yaml");
}

std::vector<Eigen::VectorXd> panda_postures() {
  std::vector<Eigen::VectorXd> postures;
  Eigen::VectorXd q(7);
  q << 0.2, -0.3, 0.1, -2.3, 0.1, 1.8, 0.4;
  postures.push_back(q);
  q << -0.6, 0.2, -0.3, -1.9, 0.3, 2.2, -0.5;
  postures.push_back(q);
  q << 0.9, 0.4, 0.2, -1.5, -0.2, 1.6, 1.0;
  postures.push_back(q);
  q << 0.0, 0.6, 0.0, -1.2, 0.0, 2.0, 0.0;
  postures.push_back(q);
  return postures;
}

// The ball centre that the held delta_N gauge makes equivalent to the truth:
// with delta_N held at 0 the ball centre absorbs the true turn about the
// last axis, c_eq = F^-1 Rz(delta_N) F c (F = T_linkN_flange, MDH).
Eigen::Vector3d gauge_equivalent_tool(const pointcal::kinematics::RobotModel& robot, double delta_last,
                                      const Eigen::Vector3d& tool) {
  const Eigen::Isometry3d& F = robot.T_linkN_flange;
  return F.inverse() * (Eigen::AngleAxisd(delta_last, Eigen::Vector3d::UnitZ()) * (F * tool));
}

TEST(ContactSolve, HoldsJointOneAndTheLastJointAsGaugesAndRecoversTheRest) {
  const auto robot = panda();
  const auto sim = pointcal::test::simulate_contacts(robot, Eigen::Vector3d::Zero(), 2e-5, 0.02, 0.05, panda_postures(), 7);
  pointcal::solver::ContactProblem problem = sim.problem;
  problem.tool_tolerance_mm = 5.0;
  const auto result = calibrate_contacts(problem);
  ASSERT_TRUE(result.converged) << result.status;
  std::vector<std::string> gauges = result.gauges;
  std::sort(gauges.begin(), gauges.end());
  EXPECT_EQ(gauges, (std::vector<std::string>{"delta_1", "delta_7"}));
  EXPECT_FALSE(result.offsets_sigma_rad[0]);
  EXPECT_FALSE(result.offsets_sigma_rad[6]);
  EXPECT_NE(result.identifiability[0].find("socket["), std::string::npos) << result.identifiability[0];
  EXPECT_NE(result.identifiability[6].find("tool_point"), std::string::npos) << result.identifiability[6];
  for (int i = 1; i < 6; ++i) {
    ASSERT_TRUE(result.offsets_sigma_rad[i]);
    EXPECT_TRUE(result.identifiable[i]) << result.identifiability[i];
    EXPECT_LT(std::abs(result.offsets_rad[i] - sim.truth.offsets_rad[i]), 4.0 * *result.offsets_sigma_rad[i])
        << "delta_" << i + 1;
    EXPECT_LT(*result.offsets_sigma_rad[i], 2e-4);
  }
  const Eigen::Vector3d tool_eq = gauge_equivalent_tool(robot, sim.truth.offsets_rad[6], sim.truth.tool_point_tip_mm);
  ASSERT_TRUE(result.tool_point_sigma_mm);
  for (int c = 0; c < 3; ++c)
    EXPECT_LT(std::abs(result.tool_point_tip_mm[c] - tool_eq[c]), 4.0 * (*result.tool_point_sigma_mm)[c]);
  EXPECT_NEAR(result.reduced_chi2, 1.0, 0.2);
  EXPECT_LT(result.residual_rms_mm, 0.1);
  ASSERT_EQ(result.distances.size(), 3u);
  for (const auto& d : result.distances) EXPECT_NEAR(d.estimated_mm, 50.0, 0.3);
}

TEST(ContactSolve, AnExactBallCentreIsNotEstimated) {
  const auto robot = panda();
  auto sim = pointcal::test::simulate_contacts(robot, Eigen::Vector3d::Zero(), 2e-5, 0.02, 0.05, panda_postures(), 3,
                                               {3, 30, 50.0, 0.3, 2e-3, 0.0});
  const auto result = calibrate_contacts(sim.problem);  // no tolerance: exact, and exactly the truth here
  ASSERT_TRUE(result.converged);
  EXPECT_FALSE(result.tool_point_sigma_mm);
  EXPECT_EQ(result.tool_point_tip_mm, Eigen::Vector3d::Zero());
  for (const auto& name : result.parameter_names) EXPECT_EQ(name.find("tool_point"), std::string::npos);
}

TEST(ContactSolve, MisuseIsNamed) {
  auto sim = pointcal::test::simulate_contacts(panda(), Eigen::Vector3d::Zero(), 2e-5, 0.02, 0.05, panda_postures(), 1,
                                               {1, 3, 50.0, 0.3, 2e-3, 1.0});
  auto problem = sim.problem;
  problem.socket_names.push_back("lonely");
  EXPECT_THROW(
      {
        try {
          calibrate_contacts(problem);
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("'lonely' has no record"), std::string::npos) << e.what();
          throw;
        }
      },
      std::invalid_argument);
  problem = sim.problem;
  problem.records[2].joints_q_rad[3] = std::nan("");
  EXPECT_THROW(calibrate_contacts(problem), std::invalid_argument);
  problem = sim.problem;
  problem.contact_noise_mm = 0.0;
  EXPECT_THROW(calibrate_contacts(problem), std::invalid_argument);
}

// Monte Carlo of sigma: err / sigma of every estimated offset and of the
// ball centre (against its gauge equivalent) over many seeds.
TEST(ContactSolve, MonteCarloSigmaIsHonest) {
  const auto robot = panda();
  const int trials = 150;
  std::vector<std::vector<double>> z(8);  // delta_2..delta_6, tool x y z
  for (int trial = 0; trial < trials; ++trial) {
    auto sim = pointcal::test::simulate_contacts(robot, Eigen::Vector3d::Zero(), 3e-5, 0.03, 0.05, panda_postures(),
                                                 1000 + trial);
    sim.problem.tool_tolerance_mm = 5.0;
    const auto result = calibrate_contacts(sim.problem);
    ASSERT_TRUE(result.converged) << "trial " << trial;
    ASSERT_EQ(result.gauges.size(), 2u) << "trial " << trial;
    for (int i = 1; i < 6; ++i)
      z[i - 1].push_back((result.offsets_rad[i] - sim.truth.offsets_rad[i]) / *result.offsets_sigma_rad[i]);
    const Eigen::Vector3d tool_eq = gauge_equivalent_tool(robot, sim.truth.offsets_rad[6], sim.truth.tool_point_tip_mm);
    for (int c = 0; c < 3; ++c)
      z[5 + c].push_back((result.tool_point_tip_mm[c] - tool_eq[c]) / (*result.tool_point_sigma_mm)[c]);
  }
  const char* names[8] = {"delta_2", "delta_3", "delta_4", "delta_5", "delta_6", "tool.x", "tool.y", "tool.z"};
  std::vector<double> pooled;
  for (int k = 0; k < 8; ++k) {
    const pointcal::validation::SigmaCheck c = pointcal::validation::sigma_check(z[k]);
    std::printf("  %-8s mean err/sigma %+.3f  std %.3f\n", names[k], c.mean, c.std);
    EXPECT_GT(c.std, 0.8) << names[k];
    EXPECT_LT(c.std, 1.2) << names[k];
    EXPECT_LT(std::abs(c.mean), 0.3) << names[k];
    pooled.insert(pooled.end(), z[k].begin(), z[k].end());
  }
  const pointcal::validation::SigmaCheck all = pointcal::validation::sigma_check(pooled);
  std::printf("  pooled rms err/sigma %.3f over %d, within 3 sigma %.1f %%\n", all.rms, all.count, 100.0 * all.within_3);
  EXPECT_GT(all.rms, 0.92);
  EXPECT_LT(all.rms, 1.08);
  EXPECT_GT(all.within_3, 0.98);
}

}  // namespace
