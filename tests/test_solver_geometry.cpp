// The fixture's true geometry off its drawing (within its tolerance): the
// model that trusts the drawing is biased by many sigma; freeing the PSD
// geometry (with the tolerance as prior) keeps the error within 3 sigma.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "aligned_poses.hpp"
#include "solver_problems.hpp"
#include "pointcal/solver/calibration.hpp"

using namespace pointcal;

TEST(SolverGeometry, FreeGeometryIsUnbiasedWhereTheDrawingTrustingModelIsNot) {
  double worst_trusting = 0, worst_free = 0;
  for (unsigned seed : {21u, 22u, 23u}) {
    test::TrueWorld world = test::default_world(seed);
    world.fixture = test::perturbed_fixture(test::dual_psd_fixture(), seed);
    const test::GeneratorNoise noise;
    const auto specs = test::random_pose_specs(world.fixture, {12, 12, 8}, seed);
    solver::CalibrationProblem problem;
    problem.robot = world.robot;
    problem.laser = test::default_laser();
    problem.fixture = test::dual_psd_fixture();  // the drawing
    problem.records = test::aligned_records(world, specs, noise, seed + 7);
    problem.noise = records::HardwareNoise{noise.joint_rad, noise.psd_mm};
    problem.T_base_fixture_guess = world.T_base_fixture;

    const solver::CalibrationResult trusting = solver::calibrate(problem);
    solver::SolverOptions options;
    options.free_psd_geometry = true;
    const solver::CalibrationResult free = solver::calibrate(problem, options);
    ASSERT_TRUE(trusting.converged) << trusting.status;
    ASSERT_TRUE(free.converged) << free.status;
    for (int i = 1; i < 6; ++i) {
      ASSERT_TRUE(trusting.offsets_sigma_rad[i] && free.offsets_sigma_rad[i]);
      const double zt = (trusting.offsets_rad[i] - world.delta_rad[i]) / *trusting.offsets_sigma_rad[i];
      const double zf = (free.offsets_rad[i] - world.delta_rad[i]) / *free.offsets_sigma_rad[i];
      worst_trusting = std::max(worst_trusting, std::abs(zt));
      worst_free = std::max(worst_free, std::abs(zf));
      EXPECT_LT(std::abs(zf), 3.0) << "seed " << seed << " delta_" << i + 1;
    }
    std::cout << "seed " << seed << ": trusting reduced chi2 " << trusting.reduced_chi2 << ", free reduced chi2 "
              << free.reduced_chi2 << "\n";
  }
  std::cout << "worst |error|/sigma: drawing trusted " << worst_trusting << ", geometry free " << worst_free << "\n";
  EXPECT_GT(worst_trusting, 10.0);
}

// The PSD deviations come back typed (result.psd_deviations, fixture order)
// and as parameters whose id says which PSD and component each is: both
// agree, every label is its id's, and the estimate is the simulator's true
// deviation (the drawn frame to the true one) within 4 sigma.
TEST(SolverGeometry, PsdDeviationsAreTypedAndMatchTheTrueFrames) {
  const unsigned seed = 24;
  test::TrueWorld world = test::default_world(seed);
  world.fixture = test::perturbed_fixture(test::dual_psd_fixture(), seed);
  const test::GeneratorNoise noise;
  solver::CalibrationProblem problem = test::nominal_problem(
      world, test::aligned_records(world, test::random_pose_specs(world.fixture, {12, 12, 8}, seed), noise, seed + 7), noise);
  problem.T_base_fixture_guess = world.T_base_fixture;
  solver::SolverOptions options;
  options.free_psd_geometry = true;
  const solver::CalibrationResult r = solver::calibrate(problem, options);
  ASSERT_TRUE(r.converged) << r.status;
  ASSERT_EQ(r.psd_deviations.size(), problem.fixture.psds.size());

  for (std::size_t i = 0; i < r.parameters.size(); ++i) {
    const solver::NamedParameter& p = r.parameters[i];
    EXPECT_EQ(p.name, solver::parameter_label(p.id, problem.fixture));
    for (std::size_t j = 0; j < i; ++j) EXPECT_FALSE(r.parameters[j].id == p.id) << p.name << " twice";
  }
  int compared = 0;
  for (std::size_t k = 0; k < problem.fixture.psds.size(); ++k) {
    if (!problem.fixture.psds[k].tolerance) continue;
    const Eigen::Isometry3d D = problem.fixture.psds[k].T_fixture_psd.inverse() * world.fixture.psds[k].T_fixture_psd;
    const Eigen::AngleAxisd tilt(D.linear());
    const Eigen::Vector3d rotation = tilt.angle() * tilt.axis();
    const double truth[4] = {D.translation().x(), D.translation().y(), rotation.x(), rotation.y()};
    for (int c = 0; c < 4; ++c) {
      const solver::ParameterId id{solver::ParameterKind::psd_deviation, static_cast<int>(k), c};
      const auto it = std::find_if(r.parameters.begin(), r.parameters.end(),
                                   [&](const solver::NamedParameter& p) { return p.id == id; });
      ASSERT_NE(it, r.parameters.end()) << solver::parameter_label(id, problem.fixture) << " not estimated";
      EXPECT_EQ(it->value, r.psd_deviations[k][static_cast<std::size_t>(c)]) << it->name;
      EXPECT_EQ(solver::is_length(id), c < 2) << it->name;
      ASSERT_TRUE(it->sigma) << it->name;
      EXPECT_LT(std::abs(it->value - truth[c]), 4.0 * *it->sigma)
          << it->name << ": " << it->value << " against the true " << truth[c] << ", sigma " << *it->sigma;
      ++compared;
    }
  }
  EXPECT_GE(compared, 8) << "two PSDs with tolerances";
  EXPECT_EQ(r.laser_deviation, (solver::Deviation{0.0, 0.0, 0.0, 0.0})) << "the laser mount was held";
}
