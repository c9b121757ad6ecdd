// The analytic derivatives of the flange pose (geometric_jacobian,
// flange_pose_derivatives) against central finite differences of flange_pose.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/jacobian.hpp"
#include "test_robots.hpp"

using namespace pointcal::kinematics;

namespace {

// h balances truncation (h^2 * arm length) and rounding (1e-16 * arm length / h).
constexpr double kStepRad = 1e-5;

Eigen::Matrix4d central_difference(const RobotModel& robot, const Eigen::VectorXd& joints, int i) {
  Eigen::VectorXd plus = joints, minus = joints;
  plus[i] += kStepRad;
  minus[i] -= kStepRad;
  return (flange_pose(robot, plus).matrix() - flange_pose(robot, minus).matrix()) / (2 * kStepRad);
}

// The arms of test_robots.hpp, plus the IRB 120 with a base frame and a tool
// frame that are neither identity nor axis-aligned.
std::vector<RobotModel> arms() {
  RobotModel mounted = pointcal::test::irb120();
  mounted.name = "IRB 120 on a tilted base with a tool";
  mounted.T_base_link0 =
      Eigen::Translation3d(250, -120, 40) * Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, -2, 0.5).normalized());
  mounted.T_linkN_flange =
      Eigen::Translation3d(12, -30, 85) * Eigen::AngleAxisd(-1.1, Eigen::Vector3d(0.3, 1, -1).normalized());
  RobotModel puma_mounted = pointcal::test::puma560_mdh();
  puma_mounted.name = "PUMA 560 (mdh) with base and tool frames";
  puma_mounted.T_base_link0 = mounted.T_base_link0;
  puma_mounted.T_linkN_flange = mounted.T_linkN_flange;
  return {pointcal::test::irb120(), pointcal::test::ur5(), pointcal::test::puma560_mdh(), mounted, puma_mounted};
}

Eigen::VectorXd random_joints(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(-3.0, 3.0);
  Eigen::VectorXd q(n);
  for (int i = 0; i < n; ++i) q[i] = angle(rng);
  return q;
}

}  // namespace

TEST(Jacobian, GeometricJacobianMatchesFiniteDifferences) {
  std::mt19937 rng(41);
  for (const RobotModel& robot : arms()) {
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::VectorXd q = random_joints(robot.joint_count(), rng);
      const Matrix6X J = geometric_jacobian(robot, q);
      ASSERT_EQ(J.cols(), robot.joint_count());
      const Eigen::Matrix3d R = flange_pose(robot, q).linear();
      for (int i = 0; i < robot.joint_count(); ++i) {
        const Eigen::Matrix4d dT = central_difference(robot, q, i);
        // Linear rows: velocity of the flange origin. Angular rows: the vee of dR/dq R^T.
        const Eigen::Vector3d v = dT.block<3, 1>(0, 3);
        const Eigen::Matrix3d W = dT.block<3, 3>(0, 0) * R.transpose();
        const Eigen::Vector3d w(W(2, 1), W(0, 2), W(1, 0));
        EXPECT_LT((J.block<3, 1>(0, i) - v).norm(), 1e-5) << robot.name << " joint " << i + 1;
        EXPECT_LT((J.block<3, 1>(3, i) - w).norm(), 1e-8) << robot.name << " joint " << i + 1;
        EXPECT_LT((W + W.transpose()).cwiseAbs().maxCoeff(), 1e-8);  // the difference is a rotation rate
      }
    }
  }
}

TEST(Jacobian, FlangePoseDerivativesMatchFiniteDifferences) {
  std::mt19937 rng(43);
  for (const RobotModel& robot : arms()) {
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::VectorXd q = random_joints(robot.joint_count(), rng);
      const std::vector<Eigen::Matrix4d> derivatives = flange_pose_derivatives(robot, q);
      ASSERT_EQ(static_cast<int>(derivatives.size()), robot.joint_count());
      for (int i = 0; i < robot.joint_count(); ++i) {
        const Eigen::Matrix4d dT = central_difference(robot, q, i);
        const Eigen::Matrix4d& D = derivatives[static_cast<std::size_t>(i)];
        EXPECT_LT((D.block<3, 3>(0, 0) - dT.block<3, 3>(0, 0)).cwiseAbs().maxCoeff(), 1e-8)
            << robot.name << " joint " << i + 1;
        EXPECT_LT((D.block<3, 1>(0, 3) - dT.block<3, 1>(0, 3)).cwiseAbs().maxCoeff(), 1e-5)
            << robot.name << " joint " << i + 1;
        EXPECT_EQ(D.row(3).cwiseAbs().maxCoeff(), 0.0);
      }
    }
  }
}

TEST(Jacobian, DerivativeWithRespectToOffsetEqualsDerivativeWithRespectToReading) {
  // theta = q + theta_offset + delta: moving delta_i moves the flange exactly like q_i.
  const RobotModel robot = pointcal::test::irb120();
  Eigen::VectorXd q(6), delta = Eigen::VectorXd::Zero(6);
  q << 0.3, -0.5, 0.2, 1.0, -0.7, 0.4;
  const Matrix6X J = geometric_jacobian(robot, q);
  for (int i = 0; i < 6; ++i) {
    Eigen::VectorXd dp = delta, dm = delta;
    dp[i] += kStepRad;
    dm[i] -= kStepRad;
    const Eigen::Vector3d v =
        (flange_pose(robot, q, dp).translation() - flange_pose(robot, q, dm).translation()) / (2 * kStepRad);
    EXPECT_LT((J.block<3, 1>(0, i) - v).norm(), 1e-5) << "joint " << i + 1;
  }
}

TEST(Jacobian, FromKeptFramesEqualsFromJointsAndTheLastFrameIsTheFlange) {
  // The overloads a solver uses to evaluate many times (storage kept from
  // call to call): the frames' last one times the tool frame is flange_pose,
  // bit for bit, and the Jacobian from them is the one from the joints; a
  // frame list of the wrong length is refused. Reused storage of another
  // arm's size must not leak into the result.
  std::mt19937 rng(47);
  std::vector<Eigen::Isometry3d> frames(11, Eigen::Isometry3d::Identity());
  Matrix6X J = Matrix6X::Constant(6, 9, 7.0);
  for (const RobotModel& robot : arms()) {
    const Eigen::VectorXd q = random_joints(robot.joint_count(), rng);
    link_frames(robot, q, frames);
    ASSERT_EQ(frames.size(), static_cast<std::size_t>(robot.joint_count() + 1)) << robot.name;
    EXPECT_EQ((frames.back() * robot.T_linkN_flange).matrix(), flange_pose(robot, q).matrix()) << robot.name;
    geometric_jacobian(robot, frames, J);
    EXPECT_EQ(J, geometric_jacobian(robot, q)) << robot.name;
    frames.pop_back();
    EXPECT_THROW(geometric_jacobian(robot, frames, J), std::invalid_argument) << robot.name;
  }
}
