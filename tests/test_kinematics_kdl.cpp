// Forward kinematics and the geometric Jacobian against orocos KDL, whose
// chain is built from KDL's own DH and Craig frames (tests/support/kdl_chain.hpp).
#include <gtest/gtest.h>

#include <random>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/jacobian.hpp"
#include "test_robots.hpp"

#ifdef POINTCAL_HAVE_KDL
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/jntarray.hpp>

#include "kdl_chain.hpp"

using namespace pointcal::kinematics;

namespace {

std::vector<RobotModel> arms() {
  RobotModel mounted = pointcal::test::ur5();
  mounted.name = "UR5 hung from a tilted base with a tool";
  mounted.T_base_link0 = Eigen::Translation3d(40, 700, 1500) * Eigen::AngleAxisd(2.8, Eigen::Vector3d(1, 0.2, 0).normalized());
  mounted.T_linkN_flange = Eigen::Translation3d(0, 25, 140) * Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, 1, 1).normalized());
  RobotModel puma_mounted = pointcal::test::puma560_mdh();
  puma_mounted.name = "PUMA 560 (mdh) with link 0 and frames";
  puma_mounted.joints[0].a_mm = 20;  // a non-trivial link 0 of the modified convention
  puma_mounted.joints[0].alpha_rad = 0.3;
  puma_mounted.T_base_link0 = mounted.T_base_link0;
  puma_mounted.T_linkN_flange = mounted.T_linkN_flange;
  return {pointcal::test::irb120(), pointcal::test::ur5(), pointcal::test::puma560_mdh(), mounted, puma_mounted};
}

}  // namespace

TEST(Kdl, ForwardKinematicsAndJacobianAgree) {
  std::mt19937 rng(53);
  std::uniform_real_distribution<double> angle(-3.0, 3.0);
  for (const RobotModel& robot : arms()) {
    const KDL::Chain chain = pointcal::test::to_kdl_chain(robot);
    ASSERT_EQ(static_cast<int>(chain.getNrOfJoints()), robot.joint_count());
    KDL::ChainFkSolverPos_recursive fk(chain);
    KDL::ChainJntToJacSolver jac_solver(chain);
    for (int trial = 0; trial < 100; ++trial) {
      Eigen::VectorXd q(robot.joint_count());
      KDL::JntArray q_kdl(robot.joint_count());
      for (int i = 0; i < q.size(); ++i) q_kdl(i) = q[i] = angle(rng);

      KDL::Frame F;
      ASSERT_GE(fk.JntToCart(q_kdl, F), 0);
      const Eigen::Isometry3d T = flange_pose(robot, q);
      for (int r = 0; r < 3; ++r) {
        EXPECT_NEAR(T.translation()(r), F.p(r), 1e-9) << robot.name;
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(T.linear()(r, c), F.M(r, c), 1e-9) << robot.name;
      }

      // KDL: reference point at the end effector, expressed in the base frame, rows [v; omega].
      KDL::Jacobian J_kdl(robot.joint_count());
      ASSERT_GE(jac_solver.JntToJac(q_kdl, J_kdl), 0);
      const Matrix6X J = geometric_jacobian(robot, q);
      for (int r = 0; r < 6; ++r) {
        for (int c = 0; c < robot.joint_count(); ++c) EXPECT_NEAR(J(r, c), J_kdl(r, c), 1e-9) << robot.name;
      }
    }
  }
}

#else
TEST(Kdl, ForwardKinematicsAndJacobianAgree) { GTEST_SKIP() << "orocos KDL not found at configure time"; }
#endif
