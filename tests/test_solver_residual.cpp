// The chain residual's auto-diff Jacobians (Jets through flange_pose and
// trace_chain) against central finite differences of the same residual in
// double, for every parameter block, on records of every target.
#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "aligned_poses.hpp"
#include "pointcal/solver/chain_residual.hpp"

using namespace pointcal;

TEST(SolverResidual, JetDerivativesEqualCentralFiniteDifferences) {
  const test::TrueWorld world = test::default_world(3);
  const auto specs = test::random_pose_specs(world.fixture, {2, 2, 2}, 9);
  const auto records = test::aligned_records(world, specs, {1e-5, 0.002, 1e-4}, 4);
  auto robot = std::make_shared<const kinematics::RobotModel>(world.robot);
  std::mt19937 rng(1);
  std::normal_distribution<double> unit(0, 1);
  for (const records::Record& record : records) {
    const kinematics::Target& target = world.fixture.targets[world.fixture.target_index(record.target)];
    std::vector<Eigen::Isometry3d> drawn;
    std::vector<bool> lit;
    std::vector<Eigen::Vector2d> readings;
    for (const auto& id : target.chain) {
      drawn.push_back(world.fixture.psds[world.fixture.psd_index(id)].T_fixture_psd);
      lit.push_back(true);
      readings.emplace_back(record.psd.at(id).x_mm, record.psd.at(id).y_mm);
    }
    const int rows = 2 * static_cast<int>(readings.size());
    // A non-trivial whitening so that it is part of what is differentiated.
    Eigen::MatrixXd W = Eigen::MatrixXd::Identity(rows, rows) * 300.0;
    W(0, rows - 1) = 40.0;
    const solver::ChainResidual residual(robot, world.laser, drawn, lit, record.joints, readings, W);
    std::unique_ptr<ceres::CostFunction> cost(solver::ChainResidual::Create(residual));
    // Parameters away from zero so every term is exercised.
    const std::vector<int> sizes = residual.block_sizes();
    std::vector<std::vector<double>> values;
    for (int size : sizes) values.emplace_back(static_cast<std::size_t>(size), 0.0);
    const int n = 6;
    for (int i = 0; i < n; ++i) values[i][0] = 1e-3 * unit(rng);
    const Eigen::Quaterniond q(world.T_base_fixture.linear());
    values[n] = {q.x(), q.y(), q.z(), q.w()};
    values[n + 1] = {world.T_base_fixture.translation().x(), world.T_base_fixture.translation().y(),
                     world.T_base_fixture.translation().z()};
    for (std::size_t k = n + 2; k < values.size(); ++k)
      values[k] = {0.05 * unit(rng), 0.05 * unit(rng), 3e-3 * unit(rng), 3e-3 * unit(rng)};
    std::vector<double*> blocks;
    for (auto& v : values) blocks.push_back(v.data());
    std::vector<std::vector<double>> jac;
    std::vector<double*> jac_ptr;
    for (int size : sizes) {
      jac.emplace_back(static_cast<std::size_t>(rows * size));
      jac_ptr.push_back(jac.back().data());
    }
    std::vector<double> r0(static_cast<std::size_t>(rows));
    ASSERT_TRUE(cost->Evaluate(blocks.data(), r0.data(), jac_ptr.data()));
    for (std::size_t b = 0; b < sizes.size(); ++b) {
      for (int c = 0; c < sizes[b]; ++c) {
        // Steps that balance truncation (h^2) against rounding: the residual is
        // computed from base-frame points of ~500 mm (rounding ~1e-13 mm,
        // x300 whitening), so a 1e-6 step of a deviation leaves ~1e-5 of
        // rounding in the difference quotient; 1e-4 leaves ~1e-7.
        const double h = b == static_cast<std::size_t>(n) ? 1e-6 : (b < static_cast<std::size_t>(n) ? 1e-6 : 1e-4);
        std::vector<double> rp(rows), rm(rows);
        const double saved = values[b][c];
        values[b][c] = saved + h;
        ASSERT_TRUE(residual(blocks.data(), rp.data()));
        values[b][c] = saved - h;
        ASSERT_TRUE(residual(blocks.data(), rm.data()));
        values[b][c] = saved;
        for (int r = 0; r < rows; ++r) {
          const double fd = (rp[r] - rm[r]) / (2 * h);
          const double ad = jac[b][static_cast<std::size_t>(r * sizes[b] + c)];
          EXPECT_NEAR(ad, fd, 1e-5 * std::max(1.0, std::abs(fd)))
              << "record " << record.id << " (" << record.target << ") block " << b << " coordinate " << c << " row " << r;
        }
      }
    }
  }
}
