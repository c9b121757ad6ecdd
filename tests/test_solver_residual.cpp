// The chain residual's Jacobians against central finite differences of the
// same residual in double, for every parameter block, on records of every
// target; and the solver's cost function (the chain rule through small Jets)
// against Ceres' dynamic auto-diff of the whole path, a second implementation.
#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <string>

#include "aligned_poses.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/solver/link_errors.hpp"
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

namespace {

/// `cost` at `blocks`: the residuals, then every block's Jacobian
/// (row-major), one vector per block. Evaluated as a solver does: the
/// residuals alone first, then with the Jacobian at the same values; and
/// once more with block `skipped`'s Jacobian not asked for (a constant
/// block), which must leave the others as they were.
std::vector<std::vector<double>> evaluated(const ceres::CostFunction& cost, const std::vector<double*>& blocks,
                                           std::size_t skipped) {
  const int rows = cost.num_residuals();
  std::vector<double> residual_only(static_cast<std::size_t>(rows));
  EXPECT_TRUE(cost.Evaluate(blocks.data(), residual_only.data(), nullptr));
  std::vector<std::vector<double>> out(1, std::vector<double>(static_cast<std::size_t>(rows)));
  std::vector<double*> jacobians;
  for (int size : cost.parameter_block_sizes()) {
    out.emplace_back(static_cast<std::size_t>(rows * size));
    jacobians.push_back(out.back().data());
  }
  EXPECT_TRUE(cost.Evaluate(blocks.data(), out[0].data(), jacobians.data()));
  for (std::size_t r = 0; r < residual_only.size(); ++r)  // the Jets' and double's arithmetic round alike to ~1 ulp
    EXPECT_NEAR(residual_only[r], out[0][r], 1e-12 * std::max(1.0, std::abs(out[0][r]))) << "residual " << r;
  std::vector<std::vector<double>> again(out.size());
  for (std::size_t b = 0; b < jacobians.size(); ++b) {
    again[b + 1].assign(out[b + 1].size(), -1.0);
    jacobians[b] = b == skipped ? nullptr : again[b + 1].data();
  }
  std::vector<double> residuals(static_cast<std::size_t>(rows));
  EXPECT_TRUE(cost.Evaluate(blocks.data(), residuals.data(), jacobians.data()));
  for (std::size_t b = 0; b < jacobians.size(); ++b)
    if (b != skipped) EXPECT_EQ(again[b + 1], out[b + 1]) << "block " << b << " with block " << skipped << " not asked for";
  return out;
}

/// Each block of `got` equals `expected`'s within 1e-11 of that block's largest entry.
void expect_same_blocks(const std::vector<std::vector<double>>& got, const std::vector<std::vector<double>>& expected,
                        const std::string& what) {
  ASSERT_EQ(got.size(), expected.size());
  for (std::size_t b = 0; b < got.size(); ++b) {
    ASSERT_EQ(got[b].size(), expected[b].size());
    double largest = 1e-9;
    for (double x : expected[b]) largest = std::max(largest, std::abs(x));
    for (std::size_t i = 0; i < got[b].size(); ++i)
      ASSERT_NEAR(got[b][i], expected[b][i], 1e-11 * largest)
          << what << (b == 0 ? ", residual " : ", Jacobian block " + std::to_string(b - 1) + " entry ") << i;
  }
}

}  // namespace

// Create's cost function (each step's Jets, chained by matrix products, the
// PSDs traced in the fixture frame) against CreateAutoDiff's (operator()
// through dynamic auto-diff, traced in the base frame): the same residuals
// and Jacobians, on records of every target, with the offsets model and the
// full model, a chain whose first PSD is dark, a quaternion that is not of
// unit length, and a whitening with off-diagonal terms. The residuals
// without Jacobians are those with them, to rounding.
TEST(SolverResidual, ChainRuleCostEqualsDynamicAutoDiff) {
  const test::TrueWorld world = test::default_world(5);
  const auto records = test::aligned_records(world, test::random_pose_specs(world.fixture, {3, 3, 3}, 21), {}, 6);
  const auto robot = std::make_shared<const kinematics::RobotModel>(world.robot);
  std::mt19937 rng(7);
  std::normal_distribution<double> unit(0, 1);
  int compared = 0;
  for (std::size_t r = 0; r < records.size(); ++r) {
    const records::Record& record = records[r];
    const kinematics::Target& target = world.fixture.targets[world.fixture.target_index(record.target)];
    std::vector<Eigen::Isometry3d> drawn;
    std::vector<bool> lit;
    std::vector<Eigen::Vector2d> readings;
    for (std::size_t k = 0; k < target.chain.size(); ++k) {
      const std::string& id = target.chain[k];
      drawn.push_back(world.fixture.psds[world.fixture.psd_index(id)].T_fixture_psd);
      const bool dark = k == 0 && target.chain.size() > 1 && r % 3 == 1;  // traced through, not read
      lit.push_back(!dark);
      if (!dark) readings.emplace_back(record.psd.at(id).x_mm, record.psd.at(id).y_mm);
    }
    const int rows = 2 * static_cast<int>(readings.size());
    Eigen::MatrixXd W = Eigen::MatrixXd::Identity(rows, rows) * 200.0;
    W(0, rows - 1) = 35.0;
    const bool full = r % 2 == 0;
    const solver::ChainResidual residual(robot, world.laser, drawn, lit, record.joints, readings, W,
                                         full ? solver::link_tilt_axes(world.robot)
                                              : std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>{});
    const std::vector<int> sizes = residual.block_sizes();
    std::vector<std::vector<double>> values;
    for (int size : sizes) values.emplace_back(static_cast<std::size_t>(size), 0.0);
    const int n = 6;
    for (int i = 0; i < n; ++i) values[i][0] = 2e-3 * unit(rng);
    const Eigen::Quaterniond q(world.T_base_fixture.linear());
    const double scale = 1.0 + 0.3 * (r % 2);  // Ceres' quaternion manifold keeps unit length, a user's value may not
    values[n] = {scale * q.x(), scale * q.y(), scale * q.z(), scale * q.w()};
    values[n + 1] = {world.T_base_fixture.translation().x() + unit(rng), world.T_base_fixture.translation().y(),
                     world.T_base_fixture.translation().z()};
    for (std::size_t k = 0; k < drawn.size() + 1; ++k)
      values[n + 2 + k] = {0.05 * unit(rng), 0.05 * unit(rng), 3e-3 * unit(rng), 3e-3 * unit(rng)};
    if (full)
      for (int c = 0; c < solver::kLinkComponents * n; ++c)
        values.back()[static_cast<std::size_t>(c)] = (c % 5 < 3 ? 0.3 : 2e-3) * unit(rng);
    std::vector<double*> blocks;
    for (auto& v : values) blocks.push_back(v.data());

    std::unique_ptr<ceres::CostFunction> chained(solver::ChainResidual::Create(residual));
    std::unique_ptr<ceres::CostFunction> reference(solver::ChainResidual::CreateAutoDiff(residual));
    const auto got = evaluated(*chained, blocks, r % sizes.size());
    expect_same_blocks(got, evaluated(*reference, blocks, r % sizes.size()),
                       "record " + std::to_string(record.id) + (full ? " (full model)" : ""));
    for (const auto& block : got) compared += static_cast<int>(block.size());
  }
  EXPECT_GT(compared, 9 * 4 * 25);
}

// A chain of three PSDs (the third placed 60 mm along the beam reflected off
// the second, its plane tilted 0.3 rad from square to it): the derivatives
// of the first PSD's deviation carried through two reflections, which the
// fixtures' two-PSD chains never reach.
TEST(SolverResidual, ThreePsdChainEqualsDynamicAutoDiff) {
  const test::TrueWorld world = test::default_world(5);
  const auto records = test::aligned_records(world, test::random_pose_specs(world.fixture, {4, 4, 0}, 23), {}, 6);
  const auto robot = std::make_shared<const kinematics::RobotModel>(world.robot);
  std::mt19937 rng(9);
  std::normal_distribution<double> unit(0, 1);
  int chains = 0;
  for (const records::Record& record : records) {
    const kinematics::Target& target = world.fixture.targets[world.fixture.target_index(record.target)];
    if (target.chain.size() != 2) continue;
    std::vector<Eigen::Isometry3d> drawn;
    std::vector<Eigen::Vector2d> readings;
    for (const std::string& id : target.chain) {
      drawn.push_back(world.fixture.psds[world.fixture.psd_index(id)].T_fixture_psd);
      readings.emplace_back(record.psd.at(id).x_mm, record.psd.at(id).y_mm);
    }
    // The beam in the fixture frame at the truth, traced through the two PSDs.
    Eigen::VectorXd joints = record.joints;
    for (int i = 0; i < 6; ++i) joints[i] += world.delta_rad[i];
    const Eigen::Isometry3d T_fixture_flange = world.T_base_fixture.inverse() * kinematics::flange_pose(world.robot, joints);
    kinematics::Ray<double> ray{T_fixture_flange * world.laser.origin_flange_mm,
                                T_fixture_flange.linear() * world.laser.direction_flange};
    for (const Eigen::Isometry3d& psd : drawn) {
      Eigen::Vector3d crossing;
      double x = 0, y = 0;
      ASSERT_TRUE(kinematics::cross_plane(ray, psd, crossing, x, y));
      ray = {crossing, kinematics::reflect<double>(ray.direction, psd.linear().col(2))};
    }
    Eigen::Isometry3d third = Eigen::Isometry3d::Identity();
    // (a rotation to rounding: the solver takes a PSD frame's rotation as orthonormal)
    third.linear() = (Eigen::Quaterniond(Eigen::AngleAxisd(0.3, ray.direction.unitOrthogonal().normalized())) *
                      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), -ray.direction))
                         .normalized()
                         .toRotationMatrix();
    third.translation() = ray.origin + 60.0 * ray.direction;
    drawn.push_back(third);
    readings.emplace_back(0.4, -0.7);
    const solver::ChainResidual residual(robot, world.laser, drawn, std::vector<bool>(3, true), record.joints, readings,
                                         Eigen::MatrixXd::Identity(6, 6) * 150.0);
    const std::vector<int> sizes = residual.block_sizes();
    std::vector<std::vector<double>> values;
    for (int size : sizes) values.emplace_back(static_cast<std::size_t>(size), 0.0);
    for (int i = 0; i < 6; ++i) values[i][0] = world.delta_rad[i] + 1e-3 * unit(rng);
    const Eigen::Quaterniond q(world.T_base_fixture.linear());
    values[6] = {q.x(), q.y(), q.z(), q.w()};
    values[7] = {world.T_base_fixture.translation().x(), world.T_base_fixture.translation().y(),
                 world.T_base_fixture.translation().z()};
    for (std::size_t k = 8; k < values.size(); ++k)
      values[k] = {0.05 * unit(rng), 0.05 * unit(rng), 3e-3 * unit(rng), 3e-3 * unit(rng)};
    std::vector<double*> blocks;
    for (auto& v : values) blocks.push_back(v.data());
    std::unique_ptr<ceres::CostFunction> chained(solver::ChainResidual::Create(residual));
    std::unique_ptr<ceres::CostFunction> reference(solver::ChainResidual::CreateAutoDiff(residual));
    expect_same_blocks(evaluated(*chained, blocks, 8), evaluated(*reference, blocks, 8),
                       "record " + std::to_string(record.id) + " (three PSDs)");
    ++chains;
  }
  EXPECT_GE(chains, 6);
}
