// `--model full` on PSD records against the generator's ground truth
// (tests/support/aligned_poses.hpp): the records are aligned on an arm whose
// joint origins are off (translations and axis tilts), found by damped Newton
// on that TRUE arm, not by the solver's model. Checked: the residual's
// derivative with respect to the origin errors against central differences,
// which errors the records cannot determine, sigma by a Monte Carlo, and
// poses the fit did not see against `--model offsets`.
#include <array>
#include <cmath>
#include <functional>
#include <cstdio>
#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "aligned_poses.hpp"
#include "solver_problems.hpp"
#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/chain_residual.hpp"
#include "pointcal/solver/cross_validation.hpp"
#include "pointcal/validation/monte_carlo.hpp"

using namespace pointcal;

namespace {

// A truth with origin errors `link` (5 n values): the generator's arm is the corrected nominal one.
test::TrueWorld world_with(const std::vector<double>& link, unsigned seed) {
  test::TrueWorld world = test::default_world(seed);
  world.robot = kinematics::with_origin_corrections(test::irb120(), solver::origin_corrections_of(test::irb120(), link));
  return world;
}

solver::CalibrationProblem problem_for(const test::TrueWorld& world, const std::vector<test::PoseSpec>& specs,
                                       unsigned seed) {
  const test::GeneratorNoise noise;
  solver::CalibrationProblem problem = test::nominal_problem(world, test::aligned_records(world, specs, noise, seed), noise);
  problem.robot = test::irb120();  // the nominal arm: the origin errors are the solver's to find
  problem.T_base_fixture_guess = world.T_base_fixture;
  problem.link_tolerance_mm = 0.3;
  problem.link_tolerance_rad = 1e-3;
  return problem;
}

solver::SolverOptions full_options() {
  solver::SolverOptions options;
  options.full_model = true;
  return options;
}

// Poses spread over the V fixture's three targets (distances 100-250 mm, rolls +-1.4 rad).
std::vector<test::PoseSpec> spread_specs(unsigned seed) {
  return test::random_pose_specs(test::dual_psd_fixture(), {30, 30, 30}, seed);
}

// One two-PSD record of the default world as a full-model chain residual,
// with its parameter values (offsets 2 mrad, origin errors 0.5 mm and
// 0.05 rad, drawn from `seed`) and the block pointers into them.
struct OneRecordCase {
  std::unique_ptr<solver::ChainResidual> residual;
  std::vector<double> offsets = std::vector<double>(6), link = std::vector<double>(30);
  std::array<double, 4> rotation{}, laser{0, 0, 0, 0};
  std::array<double, 3> translation{};
  std::vector<std::array<double, 4>> psd;
  std::vector<double*> blocks;
};

std::unique_ptr<OneRecordCase> one_record_case(unsigned seed) {
  auto c = std::make_unique<OneRecordCase>();
  const test::TrueWorld world = test::default_world(3);
  const auto records = test::aligned_records(world, test::random_pose_specs(world.fixture, {1, 0, 0}, 4), {}, 5);
  const kinematics::Target& target = world.fixture.targets[static_cast<std::size_t>(world.fixture.target_index(records[0].target))];
  std::vector<Eigen::Isometry3d> drawn;
  std::vector<Eigen::Vector2d> readings;
  for (const std::string& id : target.chain) {
    drawn.push_back(world.fixture.psds[static_cast<std::size_t>(world.fixture.psd_index(id))].T_fixture_psd);
    readings.emplace_back(records[0].psd.at(id).x_mm, records[0].psd.at(id).y_mm);
  }
  const auto robot = std::make_shared<const kinematics::RobotModel>(world.robot);
  c->residual = std::make_unique<solver::ChainResidual>(robot, world.laser, drawn, std::vector<bool>(drawn.size(), true),
                                                        records[0].joints, readings, Eigen::MatrixXd::Identity(4, 4),
                                                        solver::link_tilt_axes(world.robot));
  std::mt19937 rng(seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  for (double& d : c->offsets) d = 2e-3 * unit(rng);
  for (int k = 0; k < 30; ++k) c->link[static_cast<std::size_t>(k)] = (k % 5 < 3 ? 0.5 : 0.05) * unit(rng);
  const Eigen::Quaterniond q(world.T_base_fixture.linear());
  c->rotation = {q.x(), q.y(), q.z(), q.w()};
  const Eigen::Vector3d t = world.T_base_fixture.translation();
  c->translation = {t.x(), t.y(), t.z()};
  c->psd.assign(drawn.size(), {0, 0, 0, 0});
  for (double& d : c->offsets) c->blocks.push_back(&d);
  c->blocks.push_back(c->rotation.data());
  c->blocks.push_back(c->translation.data());
  for (auto& d : c->psd) c->blocks.push_back(d.data());
  c->blocks.push_back(c->laser.data());
  c->blocks.push_back(c->link.data());
  return c;
}

}  // namespace

// The beam's derivative with respect to the origin errors is assembled from
// twists in double (chain_residual.hpp); central differences of the residual
// itself are the independent check, with tilts large enough (0.05 rad) that
// the right Jacobian of SO(3) matters.
TEST(PsdFullModel, ResidualDerivativeOfTheOriginErrorsMatchesFiniteDifferences) {
  const auto one = one_record_case(9);
  const solver::ChainResidual& residual = *one->residual;
  std::vector<double>& offsets = one->offsets;
  std::vector<double>& link = one->link;
  const std::vector<double*>& blocks = one->blocks;
  std::unique_ptr<ceres::CostFunction> cost(solver::ChainResidual::Create(residual));
  ASSERT_EQ(static_cast<int>(blocks.size()), static_cast<int>(residual.block_sizes().size()));

  Eigen::Vector4d r0;
  std::vector<std::vector<double>> jacobian_storage;
  std::vector<double*> jacobians;
  for (int size : residual.block_sizes()) {
    jacobian_storage.emplace_back(static_cast<std::size_t>(4 * size));
    jacobians.push_back(jacobian_storage.back().data());
  }
  ASSERT_TRUE(cost->Evaluate(blocks.data(), r0.data(), jacobians.data()));
  auto residual_at = [&]() {
    Eigen::Vector4d r;
    EXPECT_TRUE(cost->Evaluate(blocks.data(), r.data(), nullptr));
    return r;
  };
  auto central_difference = [&](double& x, double h) {
    const double x0 = x;
    x = x0 + h;
    const Eigen::Vector4d plus = residual_at();
    x = x0 - h;
    const Eigen::Vector4d minus = residual_at();
    x = x0;
    return Eigen::Vector4d((plus - minus) / (2 * h));
  };
  const std::size_t link_block = blocks.size() - 1;
  double worst = 0.0;
  for (int c = 0; c < 30; ++c) {
    const Eigen::Vector4d numeric = central_difference(link[static_cast<std::size_t>(c)], c % 5 < 3 ? 1e-4 : 1e-6);
    Eigen::Vector4d analytic;
    for (int row = 0; row < 4; ++row) analytic[row] = jacobian_storage[link_block][static_cast<std::size_t>(row * 30 + c)];
    const double scale = std::max(1e-3, numeric.norm());
    worst = std::max(worst, (analytic - numeric).norm() / scale);
    EXPECT_LT((analytic - numeric).norm(), 1e-6 * scale + 1e-9) << solver::link_parameter_name(c / 5, c % 5)
                                                                  << ": analytic " << analytic.transpose()
                                                                  << ", numeric " << numeric.transpose();
  }
  // And the offsets, whose twists now run through the corrected arm.
  for (int i = 0; i < 6; ++i) {
    const Eigen::Vector4d numeric = central_difference(offsets[static_cast<std::size_t>(i)], 1e-6);
    const Eigen::Map<const Eigen::Vector4d> analytic(jacobian_storage[static_cast<std::size_t>(i)].data());
    EXPECT_LT((analytic - numeric).norm(), 1e-6 * std::max(1.0, numeric.norm())) << "delta_" << i + 1;
  }
  std::printf("origin errors: worst relative gap analytic - central difference %.2e\n", worst);
}

// The residual computes the arm once per evaluation and keeps it for the Jet
// strides that follow at the same values (ArmState). One cost function
// evaluated along a sequence of values (with and without Jacobians, a change
// of one offset, of one origin error, and back) must give exactly what a
// fresh cost function gives at each of them.
TEST(PsdFullModel, OneResidualAlongChangingValuesEqualsAFreshOneAtEach) {
  const auto one = one_record_case(11);
  const std::vector<int> sizes = one->residual->block_sizes();
  std::unique_ptr<ceres::CostFunction> reused(solver::ChainResidual::Create(*one->residual));
  auto evaluate = [&](ceres::CostFunction& cost, bool with_jacobians) {
    std::vector<double> out(4);
    std::vector<std::vector<double>> storage;
    std::vector<double*> jacobians;
    for (int size : sizes) {
      storage.emplace_back(static_cast<std::size_t>(4 * size));
      jacobians.push_back(storage.back().data());
    }
    EXPECT_TRUE(cost.Evaluate(one->blocks.data(), out.data(), with_jacobians ? jacobians.data() : nullptr));
    if (with_jacobians)
      for (const auto& j : storage) out.insert(out.end(), j.begin(), j.end());
    return out;
  };
  const double offset_2 = one->offsets[1], link_7 = one->link[7];
  const std::vector<std::function<void()>> steps = {
      [] {},                                           // the start
      [&] { one->offsets[1] = offset_2 + 1e-4; },      // one offset
      [&] { one->link[7] = link_7 - 0.01; },           // one origin error (a tilt)
      [&] { one->offsets[1] = offset_2; },             // the offset back
      [&] { one->link[7] = link_7; },                  // all back at the start
  };
  int compared = 0;
  for (std::size_t k = 0; k < steps.size(); ++k) {
    steps[k]();
    for (bool with_jacobians : {false, true, true, false}) {
      std::unique_ptr<ceres::CostFunction> fresh(solver::ChainResidual::Create(*one->residual));
      const std::vector<double> expected = evaluate(*fresh, with_jacobians);
      const std::vector<double> got = evaluate(*reused, with_jacobians);
      ASSERT_EQ(got.size(), expected.size());
      for (std::size_t i = 0; i < got.size(); ++i)
        ASSERT_EQ(got[i], expected[i]) << "step " << k << (with_jacobians ? " with" : " without") << " Jacobians, value " << i;
      compared += static_cast<int>(got.size());
    }
  }
  EXPECT_GT(compared, 5 * 2 * 4 * 40);  // the Jacobians were compared, not only the residuals
}

// With every origin error at zero the structure shows alone: joint 1's origin
// moves every beam as the fixture pose does, so it is held and named.
TEST(PsdFullModel, HoldsWhatTheRecordsCannotDetermineAndNamesIt) {
  const auto problem = problem_for(world_with(std::vector<double>(30, 0.0), 21), spread_specs(22), 23);
  const solver::CalibrationResult r = solver::calibrate(problem, full_options());
  ASSERT_TRUE(r.converged) << r.status;
  ASSERT_EQ(r.link_parameters.size(), 30u);
  ASSERT_EQ(r.origin_corrections.size(), 6u);
  EXPECT_EQ(r.gauges, std::vector<std::string>{"delta_1"});
  for (int k = 0; k < 5; ++k) {
    const auto& p = r.link_parameters[static_cast<std::size_t>(k)];
    EXPECT_TRUE(p.held) << p.name;
    EXPECT_FALSE(p.sigma) << p.name;
    EXPECT_NE(p.identifiability.find("T_base_fixture"), std::string::npos) << p.name << ": " << p.identifiability;
  }
  int kept = 0, identified = 0;
  for (const auto& p : r.link_parameters) {
    kept += !p.held;
    identified += p.identifiable;
    if (!p.held) EXPECT_TRUE(p.sigma) << p.name;
  }
  std::printf("kept %d of 30 origin errors, %d identified (the rest mostly their priors); reduced chi2 %.3f\n", kept,
              identified, r.reduced_chi2);
  EXPECT_GE(kept, 10);
  EXPECT_NEAR(r.reduced_chi2, 1.0, 0.3);
}

// Monte Carlo of sigma: the truth drawn from the priors in the parameters the
// records determine (a held one is a combination of kept ones, so a truth
// there would be absorbed and not comparable), offsets +-2 mrad.
TEST(PsdFullModel, MonteCarloSigmaIsHonest) {
  const auto specs = spread_specs(31);
  const solver::CalibrationResult first = solver::calibrate(problem_for(world_with(std::vector<double>(30, 0.0), 32), specs, 33), full_options());
  ASSERT_TRUE(first.converged) << first.status;
  std::mt19937 rng(34);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<double> z, z_identified;  // all estimated; the identified ones (the data's sigma, not the prior's) and offsets
  const int trials = 60;
  for (int trial = 0; trial < trials; ++trial) {
    std::vector<double> link(30, 0.0);
    for (const auto& p : first.link_parameters)
      if (!p.held) link[static_cast<std::size_t>(5 * p.joint + p.component)] = (p.component < 3 ? 0.3 : 1e-3) * unit(rng);
    const test::TrueWorld world = world_with(link, 100 + trial);
    const solver::CalibrationResult r = solver::calibrate(problem_for(world, specs, 200 + trial), full_options());
    EXPECT_TRUE(r.converged) << "trial " << trial << ": " << r.status;
    if (!r.converged) continue;
    for (const auto& p : r.link_parameters) {
      EXPECT_EQ(p.held, first.link_parameters[static_cast<std::size_t>(5 * p.joint + p.component)].held) << p.name;
      if (!p.sigma) continue;
      z.push_back((p.value - link[static_cast<std::size_t>(5 * p.joint + p.component)]) / *p.sigma);
      if (p.identifiable) z_identified.push_back(z.back());
    }
    for (int i = 1; i < 6; ++i)
      if (r.offsets_sigma_rad[static_cast<std::size_t>(i)]) {
        z.push_back((r.offsets_rad[i] - world.delta_rad[i]) / *r.offsets_sigma_rad[static_cast<std::size_t>(i)]);
        z_identified.push_back(z.back());
      }
  }
  for (const auto* set : {&z, &z_identified}) {
    const validation::SigmaCheck c = validation::sigma_check(*set);
    std::printf("%d trials, %d errors (%s): RMS err/sigma %.3f, %.1f %% within 3 sigma\n", trials, c.count,
                set == &z ? "every estimated origin error and offset" : "identified origin errors and offsets", c.rms,
                100.0 * c.within_3);
    EXPECT_GT(c.rms, 0.85);
    EXPECT_LT(c.rms, 1.15);
    EXPECT_GE(c.within_3, 0.98);
  }
  EXPECT_GT(z_identified.size(), z.size() / 2);
}

// Every origin error off (the held ones too): poses the fit did not see are
// predicted to the noise by the full model, not by the offsets model.
TEST(PsdFullModel, PosesItDidNotSeeArePredictedAsOffsetsCannot) {
  std::mt19937 rng(41);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<double> link(30);
  for (int c = 0; c < 30; ++c) link[static_cast<std::size_t>(c)] = (c % 5 < 3 ? 0.3 : 1e-3) * unit(rng);
  const test::TrueWorld world = world_with(link, 42);
  const auto train = problem_for(world, spread_specs(43), 44);
  const auto test_set = problem_for(world, spread_specs(45), 46);
  auto held_out_rms = [&](const solver::CalibrationResult& fit) {
    return test::residual_rms_mm(solver::evaluate_records(test_set, fit));
  };
  const solver::CalibrationResult full = solver::calibrate(train, full_options());
  const solver::CalibrationResult offsets = solver::calibrate(train);
  ASSERT_TRUE(full.converged) << full.status;
  ASSERT_TRUE(offsets.converged) << offsets.status;
  const double rms_full = held_out_rms(full), rms_offsets = held_out_rms(offsets);
  std::printf("unseen poses: RMS full %.4f mm, offsets %.4f mm (PSD noise 0.002 mm); reduced chi2 train full %.2f, offsets %.1f\n",
              rms_full, rms_offsets, full.reduced_chi2, offsets.reduced_chi2);
  EXPECT_LT(rms_full, 0.5 * rms_offsets);
  EXPECT_LT(full.reduced_chi2, 2.0);
  EXPECT_GT(offsets.reduced_chi2, 3.0);
}
