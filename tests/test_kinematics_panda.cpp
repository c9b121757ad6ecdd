// data/robots/panda-mdh.yaml (modified DH with the hand and ball in
// T_linkN_flange) against the URDF's joint origins evaluated directly
// (panda_urdf_chain.hpp): the same ball_link pose at random readings.
#include <random>

#include <gtest/gtest.h>

#include "panda_urdf_chain.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"

namespace {

TEST(PandaMdh, MatchesTheUrdfOriginChainAtRandomReadings) {
  const auto robot = pointcal::datasets::load_robot_file(POINTCAL_SOURCE_DIR "/data/robots/panda-mdh.yaml");
  ASSERT_EQ(robot.joint_count(), 7);
  std::mt19937 rng(19);
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::VectorXd q(7);
    for (int i = 0; i < 7; ++i) {
      std::uniform_real_distribution<double> in_limits(robot.joints[i].min_rad, robot.joints[i].max_rad);
      q[i] = in_limits(rng);
    }
    const Eigen::Isometry3d mdh = pointcal::kinematics::flange_pose(robot, q);
    const Eigen::Isometry3d urdf = pointcal::test::panda_urdf_ball_link(q);
    EXPECT_LT((mdh.translation() - urdf.translation()).norm(), 1e-9) << "trial " << trial;
    EXPECT_LT((mdh.linear() - urdf.linear()).norm(), 1e-12) << "trial " << trial;
  }
}

TEST(PandaMdh, LimitsAreTheUrdfs) {
  const auto robot = pointcal::datasets::load_robot_file(POINTCAL_SOURCE_DIR "/data/robots/panda-mdh.yaml");
  const double lower[7] = {-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973};
  const double upper[7] = {2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973};
  for (int i = 0; i < 7; ++i) {
    EXPECT_EQ(robot.joints[i].min_rad, lower[i]);
    EXPECT_EQ(robot.joints[i].max_rad, upper[i]);
  }
}

}  // namespace
