// Seeded trials against the generator's truth: the spread of error / sigma
// is near 1 when the whitening carries the joint noise (errors in variables),
// and sigma is several times too small when it carries the PSD noise alone.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "aligned_poses.hpp"
#include "pointcal/solver/calibration.hpp"

using namespace pointcal;

namespace {
struct Trials {
  std::vector<double> z;            // error / sigma, joints 2..6, all trials
  std::vector<double> sigma_rad;    // same order
};

Trials run(bool joint_noise_in_weights, int count) {
  Trials t;
  for (int trial = 0; trial < count; ++trial) {
    const unsigned seed = 100 + static_cast<unsigned>(trial);
    const test::TrueWorld world = test::default_world(seed);
    const test::GeneratorNoise noise;
    const auto specs = test::random_pose_specs(world.fixture, {8, 8, 6}, seed);
    solver::CalibrationProblem problem;
    problem.robot = world.robot;
    problem.laser = test::default_laser();
    problem.fixture = test::dual_psd_fixture();
    problem.records = test::aligned_records(world, specs, noise, seed + 1000);
    problem.noise = records::HardwareNoise{noise.joint_rad, noise.psd_mm};
    problem.T_base_fixture_guess = world.T_base_fixture;
    solver::SolverOptions options;
    options.joint_noise_in_weights = joint_noise_in_weights;
    const solver::CalibrationResult r = solver::calibrate(problem, options);
    EXPECT_TRUE(r.converged) << r.status;
    for (int i = 1; i < 6; ++i) {
      if (!r.offsets_sigma_rad[i]) {
        ADD_FAILURE() << "trial " << trial << " delta_" << i + 1 << " has no sigma";
        continue;
      }
      t.z.push_back((r.offsets_rad[i] - world.delta_rad[i]) / *r.offsets_sigma_rad[i]);
      t.sigma_rad.push_back(*r.offsets_sigma_rad[i]);
    }
  }
  return t;
}

double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / v.size());
}
}  // namespace

TEST(SolverStatistics, ErrorOverSigmaSpreadsAsOneWithTheFullNoiseModel) {
  const Trials full = run(true, 30);
  const double spread = rms(full.z);
  std::cout << "full noise model: rms(error/sigma) over " << full.z.size() << " estimates = " << spread << "\n";
  EXPECT_GT(spread, 0.7);
  EXPECT_LT(spread, 1.4);
  for (double z : full.z) EXPECT_LT(std::abs(z), 4.5);
}

TEST(SolverStatistics, PsdNoiseAloneGivesSigmaSeveralTimesTooSmall) {
  const Trials full = run(true, 12);
  const Trials psd_only = run(false, 12);
  std::vector<double> ratio;
  for (std::size_t k = 0; k < full.sigma_rad.size(); ++k) ratio.push_back(full.sigma_rad[k] / psd_only.sigma_rad[k]);
  std::sort(ratio.begin(), ratio.end());
  const double median_ratio = ratio[ratio.size() / 2];
  const double spread = rms(psd_only.z);
  std::cout << "PSD-only weights: sigma smaller by a median factor " << median_ratio
            << ", rms(error/sigma) = " << spread << " (full model: " << rms(full.z) << ")\n";
  EXPECT_GT(median_ratio, 3.0);
  EXPECT_GT(spread, 3.0);
}
