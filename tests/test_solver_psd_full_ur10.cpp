// `--model full` on PSD records of a real arm's link errors: the DH table of
// a UR10 as its factory calibration stores it (the deltas of d, a, theta and
// alpha per joint that Universal Robots' ROS driver tests with,
// ur_calibration/test/calibration_test.cpp, first calibration set; Apache-2.0,
// (c) 2019 FZI Forschungszentrum Informatik; the numbers only, in mm and rad).
// The generator (tests/support/aligned_poses.hpp) aligns the records on that
// TRUE table by its own damped Newton; the solver is given the ideal UR10.
// Checked: the offsets model cannot explain such an arm and is rejected, the
// full model calibrates it and predicts poses it did not see to the noise,
// and a Monte Carlo of 200 trials finds sigma honest for every estimated
// parameter.
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "aligned_poses.hpp"
#include "solver_problems.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/cross_validation.hpp"
#include "pointcal/solver/verdict.hpp"
#include "pointcal/validation/monte_carlo.hpp"

using namespace pointcal;

namespace {

kinematics::RobotModel ur10(bool factory_calibrated) {
  using kinematics::JointDh;
  const double h = M_PI / 2, l = 2 * M_PI;
  // d, a (mm), alpha (rad) of the ideal UR10, and the stored deltas (d, a in mm).
  const double d[6] = {127.3, 0, 0, 163.941, 115.7, 92.2}, a[6] = {0, -612, -572.3, 0, 0, 0},
               alpha[6] = {h, 0, 0, h, -h, 0};
  const double dd[6] = {0.65609212979853, 1444.2162376284788, 854.147723854608, -2298.9425877563705,
                        -0.01573498686836816, 0.019072435590711256};
  const double da[6] = {0.046311376834935676, -0.12568315331862312, 1.86216581161458, 0.09918593870679266,
                        0.004215462720453189, 0};
  const double dalpha[6] = {0.000211987863869334, -0.0072553625957652995, -0.013483226769541364,
                            0.0013495820227329425, -0.001263136163679901, 0};
  kinematics::RobotModel r;
  r.name = factory_calibrated ? "UR10 (factory calibration)" : "UR10";
  for (int i = 0; i < 6; ++i) {
    const double k = factory_calibrated ? 1.0 : 0.0;
    r.joints.push_back(JointDh{d[i] + k * dd[i], a[i] + k * da[i], alpha[i] + k * dalpha[i], 0, -l, l});
  }
  return r;
}

// The stored theta deltas: the true joint angle is the reading plus these.
Eigen::VectorXd ur10_theta_deltas() {
  Eigen::VectorXd t(6);
  t << -7.290070070824746e-05, -0.01713897289704999, -0.03707159413492756, 0.054279462160583214,
      1.488984257025741e-07, 1.551499479707493e-05;
  return t;
}

test::TrueWorld ur10_world() {
  test::TrueWorld w{ur10(true), ur10_theta_deltas(), Eigen::Isometry3d::Identity(), test::dual_psd_fixture(),
                    test::default_laser()};
  w.T_base_fixture = kinematics::make_isometry(Eigen::Vector3d(700, -300, 0),
                                               Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())));
  return w;
}

Eigen::VectorXd ur10_start() {
  Eigen::VectorXd s(6);
  s << 2.983109, 2.595344, -2.231253, 2.994243, -1.583466, -0.620516;
  return s;
}

solver::CalibrationProblem ur10_problem(const test::GeneratorNoise& noise, unsigned specs_seed, unsigned noise_seed) {
  const test::TrueWorld world = ur10_world();
  const auto specs = test::random_pose_specs(world.fixture, {30, 30, 30}, specs_seed);
  solver::CalibrationProblem p =
      test::nominal_problem(world, test::aligned_records(world, specs, noise, noise_seed, nullptr, ur10_start()), noise);
  p.robot = ur10(false);
  p.noise = records::HardwareNoise{test::GeneratorNoise{}.joint_rad, test::GeneratorNoise{}.psd_mm};  // also for noise-free records
  p.T_base_fixture_guess = world.T_base_fixture;
  return p;
}

solver::SolverOptions full_options() {
  solver::SolverOptions o;
  o.full_model = true;
  return o;
}

}  // namespace

// How far the stored table is from the ideal one, at the flange: millimetres
// (the metre-sized d deltas of joints 2-4 slide along their near-parallel
// axes and cancel), the size a full model must find.
TEST(Ur10FactoryCalibration, TheStoredTableIsMillimetresFromTheIdealOne) {
  const kinematics::RobotModel ideal = ur10(false), stored = ur10(true);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  double largest = 0.0, sum = 0.0;
  for (int k = 0; k < 500; ++k) {
    Eigen::VectorXd q(6);
    for (int i = 0; i < 6; ++i) q[i] = angle(rng);
    const double gap = (kinematics::flange_pose(stored, q, ur10_theta_deltas()).translation() -
                        kinematics::flange_pose(ideal, q).translation()).norm();
    largest = std::max(largest, gap);
    sum += gap;
  }
  std::printf("stored vs ideal UR10 at the flange over 500 postures: mean %.2f mm, largest %.2f mm\n", sum / 500, largest);
  EXPECT_GT(sum / 500, 0.5);
  EXPECT_LT(largest, 20.0);
}

// The cell the published system could not calibrate: an arm whose links are
// off. Offsets alone leave residuals far above the noise (rejected); the full
// model (with the job's default priors, 1 mm and 5 mrad) is accepted and
// predicts poses it did not see to the noise.
TEST(Ur10FactoryCalibration, OffsetsAloneAreRejectedTheFullModelCalibrates) {
  const test::GeneratorNoise noise;
  solver::CalibrationProblem train = ur10_problem(noise, 11, 12), unseen = ur10_problem(noise, 13, 14);
  train.link_tolerance_mm = unseen.link_tolerance_mm = 1.0;
  train.link_tolerance_rad = unseen.link_tolerance_rad = 0.005;
  const solver::CheckedCalibration offsets = solver::calibrate_with_verdict(train);
  const solver::CheckedCalibration full = solver::calibrate_with_verdict(train, full_options());
  ASSERT_TRUE(full.result.converged) << full.result.status;
  const double rms_full = test::residual_rms_mm(solver::evaluate_records(unseen, full.result));
  const double rms_offsets = test::residual_rms_mm(solver::evaluate_records(unseen, offsets.result));
  int kept = 0, identified = 0;
  for (const auto& p : full.result.link_parameters) {
    kept += !p.held;
    identified += p.identifiable;
  }
  std::printf("offsets: %s (reduced chi2 %.1f); full: %s (reduced chi2 %.3f, %d origin errors estimated, %d identified); "
              "unseen poses RMS full %.4f mm, offsets %.4f mm\n",
              offsets.verdict.accepted ? "accepted" : "rejected", offsets.result.reduced_chi2,
              full.verdict.accepted ? "accepted" : "rejected", full.result.reduced_chi2, kept, identified, rms_full, rms_offsets);
  EXPECT_FALSE(offsets.verdict.accepted);
  EXPECT_TRUE(full.verdict.accepted) << full.verdict.rejection;
  EXPECT_LT(rms_full, 0.01);  // PSD noise 0.002 mm per coordinate
  EXPECT_LT(rms_full, 0.2 * rms_offsets);
}

// Monte Carlo of sigma on the UR10 truth (no priors, so that the estimate is
// the data's alone and no prior pulls it): the truth of each estimated
// parameter is the fit of noise-free records (exact: the full model
// represents the stored table with the held parameters at 0, which the
// noise-free fit's chi2 shows), then 200 trials of noise. Every estimated
// origin error and offset: err / sigma.
TEST(Ur10FactoryCalibration, MonteCarloSigmaIsHonest) {
  solver::CalibrationProblem exact = ur10_problem(test::GeneratorNoise{0.0, 0.0, 0.0}, 21, 22);
  const solver::CalibrationResult truth = solver::calibrate(exact, full_options());
  ASSERT_TRUE(truth.converged) << truth.status;
  std::printf("noise-free fit: chi2 %.3g over %d degrees of freedom\n", truth.chi2, truth.dof);
  ASSERT_LT(truth.chi2, 1e-3);
  const int trials = 200;
  std::vector<double> z;
  int worst_trial = -1;
  double worst = 0.0;
  for (int trial = 0; trial < trials; ++trial) {
    const solver::CalibrationResult r = solver::calibrate(ur10_problem(test::GeneratorNoise{}, 21, 100 + trial), full_options());
    EXPECT_TRUE(r.converged) << "trial " << trial << ": " << r.status;
    if (!r.converged) continue;
    for (std::size_t k = 0; k < r.link_parameters.size(); ++k) {
      const auto& p = r.link_parameters[k];
      EXPECT_EQ(p.held, truth.link_parameters[k].held) << p.name << " trial " << trial;
      if (!p.sigma || p.held != truth.link_parameters[k].held) continue;
      z.push_back((p.value - truth.link_parameters[k].value) / *p.sigma);
      if (std::abs(z.back()) > worst) {
        worst = std::abs(z.back());
        worst_trial = trial;
      }
    }
    for (int i = 0; i < 6; ++i)
      if (r.offsets_sigma_rad[static_cast<std::size_t>(i)] && truth.offsets_sigma_rad[static_cast<std::size_t>(i)])
        z.push_back((r.offsets_rad[i] - truth.offsets_rad[i]) / *r.offsets_sigma_rad[static_cast<std::size_t>(i)]);
  }
  const validation::SigmaCheck c = validation::sigma_check(z);
  std::printf("%d trials, %d errors: std err/sigma %.3f (mean %+.3f), %.2f %% within 3 sigma (normal: 99.73), "
              "largest %.2f (trial %d)\n", trials, c.count, c.std, c.mean, 100.0 * c.within_3, c.largest, worst_trial);
  EXPECT_GT(c.std, 0.9);
  EXPECT_LT(c.std, 1.1);
  EXPECT_LT(std::abs(c.mean), 0.1);
  EXPECT_GE(c.within_3, 0.99);
}
