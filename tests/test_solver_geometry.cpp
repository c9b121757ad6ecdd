// The fixture's true geometry off its drawing (within its tolerance): the
// model that trusts the drawing is biased by many sigma; freeing the PSD
// geometry (with the tolerance as prior) keeps the error within 3 sigma.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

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

// The PSD and laser deviations come back typed (result.psd_deviations in
// fixture order, result.laser_deviation) and as parameters whose id says
// which PSD or mount component each is: both agree, and each estimate the
// records determine (sigma under half its prior) is the simulator's true
// deviation within 4 sigma: the PSDs' drawn frame to the true one, the
// laser's true mount set here. These records determine the mount's four
// (sigma 0.2-0.5 % of the prior); the PSD deviations stay near their
// priors (sigma 0.7-0.97 of them), so only their typed values are checked.
TEST(SolverGeometry, DeviationsAreTypedAndMatchTheTrueFrames) {
  const unsigned seed = 24;
  test::TrueWorld world = test::default_world(seed);
  world.fixture = test::perturbed_fixture(test::dual_psd_fixture(), seed);
  // The default laser is along flange z: its mount basis is e1 = x, e2 = y
  // (chain_residual.hpp, laser_mount_basis); origin moved along them,
  // direction turned about them.
  ASSERT_EQ(world.laser.direction_flange, Eigen::Vector3d::UnitZ());
  const solver::Deviation laser_truth{0.3, -0.2, 0.003, -0.002};  // within 0.5 mm / 5 mrad
  world.laser.origin_flange_mm += Eigen::Vector3d(laser_truth[0], laser_truth[1], 0.0);
  const Eigen::Vector3d turn(laser_truth[2], laser_truth[3], 0.0);
  world.laser.direction_flange = Eigen::AngleAxisd(turn.norm(), turn.normalized()) * Eigen::Vector3d::UnitZ();
  // The records cannot tell the last joint's offset from a turn of the
  // mount about the flange axis (the solver holds it as a gauge at 0 and
  // the mount takes the true offset up): a true offset of 0 there, so that
  // the mount's truth is the one set here.
  world.delta_rad[world.delta_rad.size() - 1] = 0.0;
  const test::GeneratorNoise noise;
  solver::CalibrationProblem problem = test::nominal_problem(
      world, test::aligned_records(world, test::random_pose_specs(world.fixture, {12, 12, 8}, seed), noise, seed + 7), noise);
  problem.T_base_fixture_guess = world.T_base_fixture;
  solver::SolverOptions options;
  options.free_psd_geometry = true;
  options.free_laser_mount = true;
  const solver::CalibrationResult r = solver::calibrate(problem, options);
  ASSERT_TRUE(r.converged) << r.status;
  ASSERT_EQ(r.psd_deviations.size(), problem.fixture.psds.size());
  for (const std::string& gauge : r.gauges)
    EXPECT_TRUE(gauge == "delta_1" || gauge == "delta_6") << gauge << ": a gauge the truth above does not allow for";

  std::vector<std::array<double, 4>> psd_truth;
  for (std::size_t k = 0; k < problem.fixture.psds.size(); ++k) {
    const Eigen::Isometry3d D = problem.fixture.psds[k].T_fixture_psd.inverse() * world.fixture.psds[k].T_fixture_psd;
    const Eigen::AngleAxisd tilt(D.linear());
    const Eigen::Vector3d rotation = tilt.angle() * tilt.axis();
    psd_truth.push_back({D.translation().x(), D.translation().y(), rotation.x(), rotation.y()});
  }
  int psd_columns = 0, laser_columns = 0, determined = 0;
  std::string shares;  // sigma / prior of each deviation, for the message
  for (std::size_t i = 0; i < r.parameters.size(); ++i) {
    const solver::NamedParameter& p = r.parameters[i];
    for (std::size_t j = 0; j < i; ++j) EXPECT_FALSE(r.parameters[j].id == p.id) << p.name << " twice";
    double typed = 0.0, truth = 0.0;
    if (p.id.kind == solver::ParameterKind::psd_deviation) {
      const auto k = static_cast<std::size_t>(p.id.index), c = static_cast<std::size_t>(p.id.component);
      typed = r.psd_deviations.at(k).at(c);
      truth = psd_truth.at(k).at(c);
      ++psd_columns;
    } else if (p.id.kind == solver::ParameterKind::laser_deviation) {
      typed = r.laser_deviation.at(static_cast<std::size_t>(p.id.component));
      truth = laser_truth.at(static_cast<std::size_t>(p.id.component));
      ++laser_columns;
    } else {
      continue;
    }
    EXPECT_EQ(p.value, typed) << p.name;
    EXPECT_EQ(solver::is_length(p.id), p.id.component < 2) << p.name;
    ASSERT_TRUE(p.sigma && p.prior_sigma) << p.name;
    shares += " " + p.name + " " + std::to_string(*p.sigma / *p.prior_sigma);
    if (*p.sigma > 0.5 * *p.prior_sigma) continue;  // mostly its prior: the records add little
    ++determined;
    EXPECT_LT(std::abs(p.value - truth), 4.0 * *p.sigma)
        << p.name << ": " << p.value << " against the true " << truth << ", sigma " << *p.sigma;
  }
  EXPECT_EQ(psd_columns, 8) << "two PSDs with tolerances, 4 components each";
  EXPECT_EQ(laser_columns, 4);
  EXPECT_GE(determined, 4) << "of the 12 deviations, those the records determine (sigma / prior:" << shares << ")";
}
