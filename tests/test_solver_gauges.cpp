// Gauges found from the records alone: with the laser mount free, a zero
// offset of the last joint moves the beam exactly as a mount change does, so
// delta_N is a gauge (its sigma would be the mount prior's), reported as
// such; with the mount taken as exact it is identified.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "aligned_poses.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/solver/calibration.hpp"

using namespace pointcal;

namespace {
solver::CalibrationProblem problem_of(const test::TrueWorld& world, unsigned seed) {
  const test::GeneratorNoise noise;
  solver::CalibrationProblem p;
  p.robot = world.robot;
  p.laser = test::default_laser();
  p.fixture = test::dual_psd_fixture();
  p.records = test::aligned_records(world, test::random_pose_specs(world.fixture, {8, 8, 6}, seed), noise, seed + 7);
  p.noise = records::HardwareNoise{noise.joint_rad, noise.psd_mm};
  p.T_base_fixture_guess = world.T_base_fixture;
  return p;
}
}  // namespace

TEST(SolverGauges, LastJointOffsetActsOnTheBeamAsAMountRotation) {
  // Closed form: FK(q, delta_N = x) with mount (o, u) puts the beam where
  // FK(q, 0) with mount (Rz(x) o, Rz(x) u) does, for any q.
  const test::TrueWorld world = test::default_world(3);
  const kinematics::LaserBeam laser = test::default_laser();
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> angle(-1.5, 1.5);
  const double x = 0.003;
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(x, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::VectorXd delta = Eigen::VectorXd::Zero(6), zero = Eigen::VectorXd::Zero(6);
  delta[5] = x;
  for (int k = 0; k < 5; ++k) {
    Eigen::VectorXd q(6);
    for (int j = 0; j < 6; ++j) q[j] = angle(rng);
    const Eigen::Isometry3d A = kinematics::flange_pose(world.robot, q, delta);
    const Eigen::Isometry3d B = kinematics::flange_pose(world.robot, q, zero);
    EXPECT_LT((A * laser.origin_flange_mm - B * (Rz * laser.origin_flange_mm)).norm(), 1e-9);
    EXPECT_LT((A.linear() * laser.direction_flange - B.linear() * (Rz * laser.direction_flange)).norm(), 1e-12);
  }
}

TEST(SolverGauges, FreeLaserMountMakesTheLastOffsetAGaugeNamedWithTheMount) {
  const test::TrueWorld world = test::default_world(21);
  const solver::CalibrationProblem problem = problem_of(world, 21);
  solver::SolverOptions free_mount;
  free_mount.free_laser_mount = true;
  const solver::CalibrationResult r = solver::calibrate(problem, free_mount);
  ASSERT_TRUE(r.converged) << r.status;
  EXPECT_FALSE(r.identifiable[5]) << r.identifiability[5];
  EXPECT_FALSE(r.offsets_sigma_rad[5].has_value()) << "no sigma for a gauge";
  EXPECT_EQ(r.offsets_rad[5], 0.0);
  EXPECT_NE(r.identifiability[5].find("gauge"), std::string::npos) << r.identifiability[5];
  EXPECT_NE(r.identifiability[5].find("laser."), std::string::npos) << r.identifiability[5];
  EXPECT_FALSE(r.identifiable[0]) << "delta_1 stays the fixture's gauge";
  for (int j = 1; j < 5; ++j) {
    ASSERT_TRUE(r.identifiable[static_cast<std::size_t>(j)]) << j + 1 << ": " << r.identifiability[static_cast<std::size_t>(j)];
    EXPECT_LT(std::abs(r.offsets_rad[j] - world.delta_rad[j]), 4 * *r.offsets_sigma_rad[static_cast<std::size_t>(j)])
        << "joint " << j + 1;
  }

  const solver::CalibrationResult fixed = solver::calibrate(problem, solver::SolverOptions{});
  ASSERT_TRUE(fixed.converged) << fixed.status;
  ASSERT_TRUE(fixed.identifiable[5]) << fixed.identifiability[5];
  EXPECT_LT(std::abs(fixed.offsets_rad[5] - world.delta_rad[5]), 4 * *fixed.offsets_sigma_rad[5])
      << "the generator's mount is the nominal one, so taking it as exact is right here";
}
