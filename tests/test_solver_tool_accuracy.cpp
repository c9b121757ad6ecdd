// Tool-point accuracy: the predicted sigma against a Monte Carlo of the
// offsets' covariance, and the truth errors against a closed form.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/solver/tool_accuracy.hpp"
#include "test_robots.hpp"

using namespace pointcal;

namespace {
solver::CalibrationResult result_with(const Eigen::VectorXd& offsets, const std::vector<std::optional<double>>& sigma,
                                      const Eigen::MatrixXd& correlation) {
  solver::CalibrationResult r;
  r.offsets_rad = offsets;
  r.offsets_sigma_rad = sigma;
  r.offset_correlation = correlation;
  return r;
}
}  // namespace

TEST(ToolAccuracy, PredictedSigmaMatchesMonteCarloOfTheCovariance) {
  const auto robot = test::irb120();
  Eigen::VectorXd offsets(6);
  offsets << 0, 1e-3, -2e-3, 1.5e-3, -1e-3, 2e-3;
  Eigen::MatrixXd rho = Eigen::MatrixXd::Identity(6, 6);
  rho(1, 2) = rho(2, 1) = 0.8;  // a strong correlation must be carried through
  rho(3, 5) = rho(5, 3) = -0.5;
  const std::vector<std::optional<double>> sigma{std::nullopt, 2e-5, 3e-5, 1e-5, 4e-5, 2e-5};
  const auto result = result_with(offsets, sigma, rho);
  solver::ToolAccuracyOptions options;
  options.samples = 5;
  const auto accuracy = solver::tool_accuracy(robot, result, std::nullopt, options);
  ASSERT_EQ(accuracy.samples.size(), 5u);
  EXPECT_EQ(accuracy.unidentified_joints, "1");
  EXPECT_FALSE(accuracy.calibrated.has_value());

  // Draw offsets from N(offsets, S) and measure the tool point's RMS radial spread.
  const Eigen::MatrixXd S = solver::offset_covariance(result);
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(6, 6);
  L.bottomRightCorner(5, 5) = S.bottomRightCorner(5, 5).llt().matrixL();
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  for (const auto& sample : accuracy.samples) {
    double sum_sq = 0.0;
    const int draws = 4000;
    for (int k = 0; k < draws; ++k) {
      Eigen::VectorXd z(6);
      for (int i = 0; i < 6; ++i) z[i] = normal(rng);
      const Eigen::VectorXd delta = offsets + L * z;
      const Eigen::Vector3d p = kinematics::flange_pose(robot, sample.q, delta) * options.tool_point_flange_mm;
      sum_sq += (p - sample.tool_point_base_mm).squaredNorm();
    }
    const double mc_sigma = std::sqrt(sum_sq / draws);
    EXPECT_NEAR(sample.predicted_sigma_mm / mc_sigma, 1.0, 0.06);
  }
}

TEST(ToolAccuracy, Joint1OffsetErrorIsTheChordOfTheBaseRotation) {
  // An error delta on joint 1 alone rotates the tool point about the base z
  // axis: its displacement is the chord 2 r sin(delta / 2), r its distance from the axis.
  const auto robot = test::irb120();
  Eigen::VectorXd truth = Eigen::VectorXd::Zero(6);
  truth[0] = 4e-3;
  const std::vector<std::optional<double>> sigma{std::nullopt, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5};
  const auto result = result_with(Eigen::VectorXd::Zero(6), sigma, Eigen::MatrixXd::Identity(6, 6));
  const auto accuracy = solver::tool_accuracy(robot, result, truth);
  ASSERT_TRUE(accuracy.calibrated && accuracy.uncalibrated && accuracy.identified);
  for (const auto& sample : accuracy.samples) {
    const Eigen::Vector3d p = kinematics::flange_pose(robot, sample.q, truth) * Eigen::Vector3d(0, 0, 100);
    const double chord = 2.0 * std::hypot(p.x(), p.y()) * std::sin(truth[0] / 2);
    EXPECT_NEAR(*sample.uncalibrated_error_mm, chord, 1e-9);
    EXPECT_NEAR(*sample.calibrated_error_mm, chord, 1e-9);  // the data could not tell joint 1
    EXPECT_NEAR(*sample.identified_error_mm, 0.0, 1e-9);    // with joint 1 from the truth nothing is left
  }
  // A rotation of the whole workspace about the base axis: re-teaching the
  // work object (a rigid registration of the base frame) absorbs all of it.
  ASSERT_TRUE(accuracy.registered);
  EXPECT_GT(accuracy.calibrated->mean_mm, 0.5);
  EXPECT_LT(accuracy.registered->max_mm, 1e-9);
  EXPECT_GT(accuracy.uncalibrated->max_mm, accuracy.uncalibrated->p95_mm - 1e-12);
}

TEST(ToolAccuracy, RegistrationDoesNotAbsorbAnOffsetOfAnInnerJoint) {
  // delta_2 bends the arm: no rigid motion of the base frame undoes it, so
  // the registered error stays of the order of the calibrated one.
  const auto robot = test::irb120();
  Eigen::VectorXd truth = Eigen::VectorXd::Zero(6);
  truth[1] = 2e-3;
  const std::vector<std::optional<double>> sigma(6, 1e-5);
  const auto accuracy = solver::tool_accuracy(robot, result_with(Eigen::VectorXd::Zero(6), sigma,
                                                                 Eigen::MatrixXd::Identity(6, 6)), truth);
  ASSERT_TRUE(accuracy.registered && accuracy.calibrated);
  EXPECT_GT(accuracy.registered->mean_mm, 0.1 * accuracy.calibrated->mean_mm);
}

TEST(ToolAccuracy, DistanceStatsByHand) {
  std::vector<double> d;
  for (int i = 1; i <= 100; ++i) d.push_back(i);
  const auto stats = solver::distance_stats(d);
  EXPECT_DOUBLE_EQ(stats.mean_mm, 50.5);
  EXPECT_DOUBLE_EQ(stats.p95_mm, 95.0);
  EXPECT_DOUBLE_EQ(stats.max_mm, 100.0);
}

TEST(ToolAccuracy, RefusesMismatchedSizes) {
  const auto robot = test::irb120();
  const auto result = result_with(Eigen::VectorXd::Zero(5), std::vector<std::optional<double>>(5), Eigen::MatrixXd());
  EXPECT_THROW(solver::tool_accuracy(robot, result, std::nullopt), std::invalid_argument);
}
