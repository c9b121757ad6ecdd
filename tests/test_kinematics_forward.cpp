// Forward kinematics against hand-worked poses and against a second
// formulation (product of exponentials built from the zero-pose axes).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/jacobian.hpp"
#include "test_robots.hpp"

using namespace pointcal::kinematics;
using pointcal::test::irb120;
using pointcal::test::puma560_mdh;
using pointcal::test::ur5;

TEST(ForwardKinematics, Irb120ZeroPoseIsAbbTool0) {
  const RobotModel robot = irb120();
  const Eigen::Isometry3d T = flange_pose(robot, Eigen::VectorXd::Zero(6));
  EXPECT_NEAR((T.translation() - Eigen::Vector3d(374, 0, 630)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((T.linear().col(2) - Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-12);   // tool z along base +x
  EXPECT_NEAR((T.linear().col(0) + Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);   // tool x along base -z
}

TEST(ForwardKinematics, Ur5ZeroPoseByHand) {
  // At q = 0 the UR5 lies stretched along -x: x = a2 + a3, y = -(d4 + d6), z = d1 - d5.
  const Eigen::Isometry3d T = flange_pose(ur5(), Eigen::VectorXd::Zero(6));
  EXPECT_NEAR((T.translation() - Eigen::Vector3d(-817.25, -191.45, 89.159 - 94.65)).norm(), 0.0, 1e-9);
}

TEST(ForwardKinematics, Irb120Joint2ForwardTiltByHand) {
  // Joint 2 at +90 deg lays the upper arm forward along +x: the elbow at
  // (270, 0, 290), the 70 mm elbow offset along +x, and forearm plus flange
  // (302 + 72 mm) hanging down along -z.
  Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
  q[1] = M_PI / 2;
  const Eigen::Isometry3d T = flange_pose(irb120(), q);
  EXPECT_NEAR((T.translation() - Eigen::Vector3d(270 + 70, 0, 290 - 302 - 72)).norm(), 0.0, 1e-9);
}

// Product of exponentials: T(q) = prod_i exp(xi_i q_i) * T(0), with the joint
// twists taken from the frames at q = 0. An independent formulation of FK.
static Eigen::Isometry3d poe_flange(const RobotModel& robot, const Eigen::VectorXd& q) {
  const auto frames0 = link_frames(robot, Eigen::VectorXd::Zero(robot.joint_count()));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < robot.joint_count(); ++i) {
    const bool standard = robot.convention == DhConvention::standard;
    const Eigen::Isometry3d& F = standard ? frames0[i] : frames0[i + 1];
    const Eigen::Vector3d w = F.linear().col(2), p = F.translation();
    Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
    E.linear() = Eigen::AngleAxisd(q[i], w).toRotationMatrix();
    E.translation() = p - E.linear() * p;  // rotation about the axis through p
    T = T * E;
  }
  return T * frames0.back() * robot.T_linkN_flange;
}

TEST(ForwardKinematics, AgreesWithProductOfExponentials) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-3.0, 3.0);
  for (const RobotModel& robot : {irb120(), ur5(), puma560_mdh()}) {
    for (int trial = 0; trial < 50; ++trial) {
      Eigen::VectorXd q(robot.joint_count());
      for (int i = 0; i < q.size(); ++i) q[i] = angle(rng);
      const Eigen::Isometry3d A = flange_pose(robot, q), B = poe_flange(robot, q);
      EXPECT_LT((A.matrix() - B.matrix()).cwiseAbs().maxCoeff(), 1e-9) << robot.name;
    }
  }
}

TEST(ForwardKinematics, ModifiedDhReexpressedInStandardDhIsTheSameArm) {
  const RobotModel mdh = puma560_mdh();
  const RobotModel std_dh = to_standard_dh(mdh);
  ASSERT_EQ(std_dh.convention, DhConvention::standard);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> angle(-3.0, 3.0);
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::VectorXd q(6);
    for (int i = 0; i < 6; ++i) q[i] = angle(rng);
    EXPECT_LT((flange_pose(mdh, q).matrix() - flange_pose(std_dh, q).matrix()).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(ForwardKinematics, OffsetsAddToReadings) {
  const RobotModel robot = irb120();
  Eigen::VectorXd q(6), delta(6);
  q << 0.1, -0.2, 0.3, -0.4, 0.5, -0.6;
  delta << 1e-3, -2e-3, 3e-3, -4e-3, 5e-3, -6e-3;
  EXPECT_LT((flange_pose(robot, q, delta).matrix() - flange_pose(robot, Eigen::VectorXd(q + delta)).matrix())
                .cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_THROW(flange_pose(robot, Eigen::VectorXd::Zero(5)), std::invalid_argument);
}
