// flange_pose evaluated on ceres::Jet: its values equal the double
// evaluation and its derivatives (position and orientation entries, and a
// flange point mapped to the base) equal central finite differences.
#include <gtest/gtest.h>

#include <ceres/jet.h>

#include <cmath>
#include <random>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "test_robots.hpp"

using namespace pointcal::kinematics;

namespace {

constexpr double kStepRad = 1e-5;

template <int N>
std::vector<ceres::Jet<double, N>> seeded_jets(const Eigen::VectorXd& q) {
  std::vector<ceres::Jet<double, N>> jets(N);
  for (int i = 0; i < N; ++i) jets[static_cast<std::size_t>(i)] = ceres::Jet<double, N>(q[i], i);
  return jets;
}

// Checks every entry of the 3x4 upper part of T_base_flange and of T * p_flange.
template <int N>
void expect_jet_matches_finite_differences(const RobotModel& robot, const Eigen::VectorXd& q) {
  using Jet = ceres::Jet<double, N>;
  ASSERT_EQ(robot.joint_count(), N);
  const std::vector<Jet> joints = seeded_jets<N>(q);
  const Isometry3<Jet> T = flange_pose<Jet>(robot, std::span<const Jet>(joints));
  const Eigen::Vector3d p_flange(15.0, -40.0, 120.0);  // e.g. a point of the laser beam, mm
  const Vector3<Jet> p_base = T * p_flange.cast<Jet>();

  const Eigen::Isometry3d T0 = flange_pose(robot, q);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(T.matrix()(r, c).a, T0.matrix()(r, c), 1e-12);
  }
  for (int i = 0; i < N; ++i) {
    Eigen::VectorXd plus = q, minus = q;
    plus[i] += kStepRad;
    minus[i] -= kStepRad;
    const Eigen::Isometry3d Tp = flange_pose(robot, plus), Tm = flange_pose(robot, minus);
    const Eigen::Matrix4d dT = (Tp.matrix() - Tm.matrix()) / (2 * kStepRad);
    const Eigen::Vector3d dp = (Tp * p_flange - Tm * p_flange) / (2 * kStepRad);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(T.linear()(r, c).v[i], dT(r, c), 1e-8) << robot.name << " R(" << r << "," << c << ") joint " << i + 1;
      }
      EXPECT_NEAR(T.translation()(r).v[i], dT(r, 3), 1e-5) << robot.name << " p(" << r << ") joint " << i + 1;
      EXPECT_NEAR(p_base(r).v[i], dp(r), 1e-5) << robot.name << " point(" << r << ") joint " << i + 1;
    }
  }
}

}  // namespace

TEST(AutoDiff, FlangePoseJetDerivativesMatchFiniteDifferences) {
  RobotModel mounted = pointcal::test::puma560_mdh();
  mounted.name = "PUMA 560 (mdh) with base and tool frames";
  mounted.T_base_link0 = Eigen::Translation3d(-80, 300, 15) * Eigen::AngleAxisd(0.9, Eigen::Vector3d(1, 1, 0).normalized());
  mounted.T_linkN_flange = Eigen::Translation3d(3, 4, 90) * Eigen::AngleAxisd(0.25, Eigen::Vector3d::UnitY());
  std::mt19937 rng(47);
  std::uniform_real_distribution<double> angle(-3.0, 3.0);
  for (const RobotModel& robot : {pointcal::test::irb120(), pointcal::test::ur5(), pointcal::test::puma560_mdh(), mounted}) {
    for (int trial = 0; trial < 10; ++trial) {
      Eigen::VectorXd q(6);
      for (int i = 0; i < 6; ++i) q[i] = angle(rng);
      expect_jet_matches_finite_differences<6>(robot, q);
    }
  }
}

TEST(AutoDiff, WorksForOtherJointCounts) {
  RobotModel seven = pointcal::test::irb120();
  seven.name = "7-joint";
  seven.joints.push_back(JointDh{50, 20, M_PI / 3, 0.2, -3, 3});
  Eigen::VectorXd q(7);
  q << 0.4, -0.3, 0.8, -1.2, 0.9, 2.0, -0.6;
  expect_jet_matches_finite_differences<7>(seven, q);
}
