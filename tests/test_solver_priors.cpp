// The priors a problem may carry beyond the tolerances (calibration.hpp:
// fixture_prior about T_base_fixture_guess, offset_prior_rad about 0), as the
// servo's refinement uses them. Checked against the closed form of Gaussian
// fusion: a linear-Gaussian posterior with prior information D about x0 has
// covariance C = (C_data^-1 + D)^-1 and mean x_data - C D (x_data - x0), where
// x_data, C_data are the solve without the prior. The records come from a
// true world (aligned_poses.hpp); both solves are the solver's, the fusion is
// computed here.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Dense>

#include "aligned_poses.hpp"
#include "pointcal/solver/calibration.hpp"

using namespace pointcal;

namespace {

solver::CalibrationProblem true_world_problem(unsigned seed) {
  const test::TrueWorld world = test::default_world(seed);
  const test::GeneratorNoise noise;
  solver::CalibrationProblem problem;
  problem.robot = world.robot;
  problem.laser = world.laser;
  problem.fixture = world.fixture;
  problem.records = test::aligned_records(world, test::random_pose_specs(world.fixture, {4, 4, 4}, seed), noise, seed + 3);
  problem.noise = records::HardwareNoise{noise.joint_rad, noise.psd_mm};
  // A guess off the truth by millimetres and milliradians, as the camera's.
  Eigen::Isometry3d guess = world.T_base_fixture;
  guess.translation() += Eigen::Vector3d(1.5, -2.0, 1.0);
  guess.linear() = Eigen::AngleAxisd(0.004, Eigen::Vector3d(1, 2, -1).normalized()).toRotationMatrix() * guess.linear();
  problem.T_base_fixture_guess = guess;
  return problem;
}

// The closed form: posterior covariance C and the shift of the mean from x_data.
struct Fusion {
  Eigen::MatrixXd C;
  Eigen::VectorXd shift;
};
Fusion fused_gaussians(const Eigen::MatrixXd& data_covariance, const Eigen::VectorXd& x_data, const Eigen::VectorXd& x0,
                       const Eigen::VectorXd& D) {
  Fusion f;
  f.C = (data_covariance.inverse() + Eigen::MatrixXd(D.asDiagonal())).inverse();
  f.shift = -f.C * D.asDiagonal() * (x_data - x0);
  return f;
}

bool is_translation(const solver::ParameterId& id) { return id.kind == solver::ParameterKind::fixture_translation; }
bool is_offset(const solver::ParameterId& id) { return id.kind == solver::ParameterKind::joint_offset; }

}  // namespace

TEST(SolverPriors, OffsetAndFixturePriorsFuseAsGaussiansDo) {
  solver::CalibrationProblem problem = true_world_problem(41);
  const solver::CalibrationResult data = solver::calibrate(problem);
  ASSERT_TRUE(data.converged) << data.status;
  const int P = static_cast<int>(data.parameters.size());
  ASSERT_EQ(data.parameter_covariance.rows(), P);

  // Priors as strong as the records in the directions they constrain: the
  // median offset sigma and the largest translation sigma.
  std::vector<double> offset_sigmas;
  double translation_sigma = 0.0;
  for (int k = 0; k < P; ++k) {
    const solver::NamedParameter& p = data.parameters[static_cast<std::size_t>(k)];
    ASSERT_TRUE(p.sigma) << p.name;
    if (is_offset(p.id)) offset_sigmas.push_back(*p.sigma);
    if (is_translation(p.id)) translation_sigma = std::max(translation_sigma, *p.sigma);
  }
  ASSERT_GE(offset_sigmas.size(), 4u);
  std::sort(offset_sigmas.begin(), offset_sigmas.end());
  const double offset_prior = offset_sigmas[offset_sigmas.size() / 2];
  problem.offset_prior_rad = offset_prior;
  problem.fixture_prior = solver::FixturePosePrior{translation_sigma, 100.0};  // the rotation's prior negligible
  const solver::CalibrationResult fused = solver::calibrate(problem);
  ASSERT_TRUE(fused.converged) << fused.status;
  ASSERT_EQ(static_cast<int>(fused.parameters.size()), P);

  // The closed form over the same columns.
  Eigen::VectorXd x_data(P), x0 = Eigen::VectorXd::Zero(P), D = Eigen::VectorXd::Zero(P);
  int prior_rows = 0;
  for (int k = 0; k < P; ++k) {
    const solver::NamedParameter& p = data.parameters[static_cast<std::size_t>(k)];
    ASSERT_EQ(fused.parameters[static_cast<std::size_t>(k)].name, p.name);
    x_data[k] = p.value;
    if (is_offset(p.id)) {
      D[k] = 1.0 / (offset_prior * offset_prior);
      ++prior_rows;
    }
    if (is_translation(p.id)) {
      D[k] = 1.0 / (translation_sigma * translation_sigma);
      x0[k] = problem.T_base_fixture_guess->translation()[p.id.component];
    }
  }
  prior_rows += 6;  // the fixture prior's rows, rotation included
  const auto [C, shift] = fused_gaussians(data.parameter_covariance, x_data, x0, D);
  int checked = 0;
  for (int k = 0; k < P; ++k) {
    const solver::NamedParameter& p = fused.parameters[static_cast<std::size_t>(k)];
    if (!is_offset(p.id) && !is_translation(p.id)) continue;
    ASSERT_TRUE(p.sigma) << p.name;
    const double expected = x_data[k] + shift[k];
    const double moved = std::abs(shift[k]);
    EXPECT_NEAR(p.value, expected, 0.02 * moved + 0.02 * std::sqrt(C(k, k)))
        << p.name << ": without the prior " << x_data[k] << ", shift " << shift[k];
    EXPECT_NEAR(*p.sigma / std::sqrt(C(k, k)), 1.0, 0.02) << p.name;
    EXPECT_LT(*p.sigma, 0.9 * *data.parameters[static_cast<std::size_t>(k)].sigma) << p.name << " gains from its prior";
    ++checked;
  }
  EXPECT_GE(checked, 7);
  // The prior rows count as residuals.
  EXPECT_EQ(fused.dof, data.dof + prior_rows);
  // The offsets' parameters say which prior they had; the fixture's do not (their values are not deviations).
  for (const solver::NamedParameter& p : fused.parameters) {
    if (is_offset(p.id)) {
      ASSERT_TRUE(p.prior_sigma) << p.name;
      EXPECT_EQ(*p.prior_sigma, offset_prior);
    }
    if (is_translation(p.id)) EXPECT_FALSE(p.prior_sigma) << p.name;
  }
}

// The rotation prior, sigma per rotation-vector radian (R = exp([w]) R_guess;
// with one sigma for the three axes, base or fixture axes are the same
// prior): fused as Gaussians in the solve's tangent (Ceres' quaternion
// manifold, half the rotation vector), every parameter moved by the closed
// form's shift and its sigma the closed form's.
TEST(SolverPriors, TheFixtureRotationPriorFusesAsGaussiansDo) {
  solver::CalibrationProblem problem = true_world_problem(44);
  const solver::CalibrationResult data = solver::calibrate(problem);
  ASSERT_TRUE(data.converged) << data.status;
  const int P = static_cast<int>(data.parameters.size());
  double tangent_sigma = 0.0;
  for (const solver::NamedParameter& p : data.parameters)
    if (p.id.kind == solver::ParameterKind::fixture_rotation) tangent_sigma = std::max(tangent_sigma, p.sigma.value());
  const double rotation_prior = 2.0 * tangent_sigma;  // per rotation-vector radian
  problem.fixture_prior = solver::FixturePosePrior{1e4, rotation_prior};
  const solver::CalibrationResult fused = solver::calibrate(problem);
  ASSERT_TRUE(fused.converged) << fused.status;
  ASSERT_EQ(static_cast<int>(fused.parameters.size()), P);

  // The prior's centre in the tangent at the data's estimate: half the rotation vector from it to the guess.
  const Eigen::AngleAxisd to_guess(problem.T_base_fixture_guess->linear() * data.T_base_fixture.linear().transpose());
  const Eigen::Vector3d centre = 0.5 * to_guess.angle() * to_guess.axis();
  const Eigen::AngleAxisd moved(fused.T_base_fixture.linear() * data.T_base_fixture.linear().transpose());
  const Eigen::Vector3d fused_tangent = 0.5 * moved.angle() * moved.axis();
  Eigen::VectorXd x_data(P), x0 = Eigen::VectorXd::Zero(P), D = Eigen::VectorXd::Zero(P);
  for (int k = 0; k < P; ++k) {
    const solver::NamedParameter& p = data.parameters[static_cast<std::size_t>(k)];
    ASSERT_EQ(fused.parameters[static_cast<std::size_t>(k)].name, p.name);
    x_data[k] = p.value;  // a rotation's: 0, the tangent at the estimate
    if (p.id.kind == solver::ParameterKind::fixture_rotation) {
      x0[k] = centre[p.id.component];
      D[k] = 4.0 / (rotation_prior * rotation_prior);
    }
  }
  const auto [C, shift] = fused_gaussians(data.parameter_covariance, x_data, x0, D);
  double largest = 0.0;
  for (int k = 0; k < P; ++k) {
    const solver::NamedParameter& p = fused.parameters[static_cast<std::size_t>(k)];
    const double got = p.id.kind == solver::ParameterKind::fixture_rotation ? fused_tangent[p.id.component]
                                                                           : p.value - x_data[k];
    EXPECT_NEAR(got, shift[k], 0.03 * std::abs(shift[k]) + 0.03 * std::sqrt(C(k, k))) << p.name;
    EXPECT_NEAR(p.sigma.value() / std::sqrt(C(k, k)), 1.0, 0.03) << p.name;
    largest = std::max(largest, std::abs(shift[k]) / std::sqrt(C(k, k)));
  }
  EXPECT_GT(largest, 3.0) << "the prior should move the estimate by several sigma";
}

TEST(SolverPriors, ATightFixturePriorHoldsTheGuessRotationAndAll) {
  solver::CalibrationProblem problem = true_world_problem(42);
  problem.fixture_prior = solver::FixturePosePrior{1e-7, 1e-9};
  const solver::CalibrationResult r = solver::calibrate(problem);
  ASSERT_FALSE(r.records.empty()) << r.status;
  const Eigen::Isometry3d& guess = *problem.T_base_fixture_guess;
  EXPECT_LT((r.T_base_fixture.translation() - guess.translation()).norm(), 1e-5);
  EXPECT_LT(Eigen::AngleAxisd(r.T_base_fixture.linear() * guess.linear().transpose()).angle(), 1e-7);
  // Without the prior the records move the fixture back to the truth, millimetres away.
  problem.fixture_prior.reset();
  const solver::CalibrationResult free = solver::calibrate(problem);
  ASSERT_TRUE(free.converged) << free.status;
  EXPECT_GT((free.T_base_fixture.translation() - guess.translation()).norm(), 1.0);
}

TEST(SolverPriors, PriorsThatCannotBeUsedAreRefused) {
  auto expect_refused = [](solver::CalibrationProblem problem, const std::string& fragment) {
    try {
      solver::calibrate(problem);
      ADD_FAILURE() << "no exception for " << fragment;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  const solver::CalibrationProblem base = true_world_problem(43);
  auto p = base;
  p.T_base_fixture_guess.reset();
  p.fixture_prior = solver::FixturePosePrior{1.0, 0.01};
  expect_refused(p, "needs T_base_fixture_guess");
  p = base;
  p.fixture_prior = solver::FixturePosePrior{0.0, 0.01};
  expect_refused(p, "translation_mm and rotation_rad must be > 0");
  p = base;
  p.fixture_prior = solver::FixturePosePrior{1.0, std::numeric_limits<double>::infinity()};
  expect_refused(p, "translation_mm and rotation_rad must be > 0");
  p = base;
  p.fixture_prior = solver::FixturePosePrior{1.0, 0.01};
  p.T_base_fixture_guess->translation().x() = std::nan("");
  expect_refused(p, "T_base_fixture_guess is not finite");
  p = base;
  p.offset_prior_rad = std::nan("");
  expect_refused(p, "offset_prior_rad must be > 0");
  p = base;
  p.offset_prior_rad = -1e-3;
  expect_refused(p, "offset_prior_rad must be > 0");
}
