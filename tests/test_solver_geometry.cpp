// The fixture's true geometry off its drawing (within its tolerance): the
// model that trusts the drawing is biased by many sigma; freeing the PSD
// geometry (with the tolerance as prior) keeps the error within 3 sigma.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "aligned_poses.hpp"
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
