// Inverse kinematics checked by forward kinematics: round trips from random
// joints, the size of the closed-form solution set, limits, unreachable
// poses, zero offsets, singular wrists, and the numeric path for arms without
// a closed form (UR5, redundant and 5-joint arms).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/SVD>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/inverse_kinematics.hpp"
#include "pointcal/kinematics/jacobian.hpp"
#include "pointcal/kinematics/target_geometry.hpp"
#include "test_robots.hpp"

using namespace pointcal::kinematics;
using pointcal::test::irb120;
using pointcal::test::puma560_mdh;
using pointcal::test::ur5;

namespace {

// Uniform inside the limits, kept 0.05 rad off them so the truth is not a boundary case.
Eigen::VectorXd random_joints(const RobotModel& robot, std::mt19937& rng) {
  Eigen::VectorXd q(robot.joint_count());
  for (int i = 0; i < q.size(); ++i) {
    const JointDh& j = robot.joints[static_cast<std::size_t>(i)];
    q[i] = std::uniform_real_distribution<double>(j.min_rad + 0.05, j.max_rad - 0.05)(rng);
  }
  return q;
}

// Position (mm) and rotation angle (rad) between two poses.
double position_gap_mm(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B) {
  return (A.translation() - B.translation()).norm();
}
double rotation_gap_rad(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B) {
  return Eigen::AngleAxisd(A.linear().transpose() * B.linear()).angle();
}

double distance_to_nearest(const std::vector<Eigen::VectorXd>& solutions, const Eigen::VectorXd& q) {
  double best = INFINITY;
  for (const Eigen::VectorXd& s : solutions) best = std::min(best, (s - q).cwiseAbs().maxCoeff());
  return best;
}

void expect_all_reproduce(const RobotModel& robot, const std::vector<Eigen::VectorXd>& solutions,
                          const Eigen::Isometry3d& T, const Eigen::VectorXd& delta, bool within_limits = true) {
  for (const Eigen::VectorXd& s : solutions) {
    ASSERT_TRUE(s.allFinite());
    const Eigen::Isometry3d T_s = flange_pose(robot, s, delta);
    EXPECT_LT(position_gap_mm(T_s, T), 1e-7) << robot.name << " q = " << s.transpose();
    EXPECT_LT(rotation_gap_rad(T_s, T), 1e-9) << robot.name << " q = " << s.transpose();
    if (within_limits) EXPECT_TRUE(robot.within_limits(s)) << robot.name << " q = " << s.transpose();
  }
}

// Smallest singular value of the Jacobian with positions in metres: small
// near a singularity, where another branch lies within a seed's reach.
double conditioning(const RobotModel& robot, const Eigen::VectorXd& q) {
  Eigen::MatrixXd J = geometric_jacobian(robot, q);
  J.topRows(3) /= 1000.0;
  return Eigen::JacobiSVD<Eigen::MatrixXd>(J).singularValues().minCoeff();
}

Eigen::VectorXd zeros(const RobotModel& robot) { return Eigen::VectorXd::Zero(robot.joint_count()); }

}  // namespace

TEST(InverseKinematics, ClosedFormStructureIsRecognised) {
  EXPECT_TRUE(has_closed_form_ik(irb120()));
  EXPECT_TRUE(has_closed_form_ik(puma560_mdh()));
  EXPECT_FALSE(has_closed_form_ik(ur5()));  // d5 != 0: the wrist is not spherical
  RobotModel offset_wrist = irb120();
  offset_wrist.joints[4].a_mm = 5.0;
  EXPECT_FALSE(has_closed_form_ik(offset_wrist));
  RobotModel five = irb120();
  five.joints.pop_back();
  EXPECT_FALSE(has_closed_form_ik(five));
}

TEST(InverseKinematics, ClosedFormRoundTripContainsTheTruth) {
  std::mt19937 rng(11);
  for (const RobotModel& robot : {irb120(), puma560_mdh()}) {
    for (int trial = 0; trial < 200; ++trial) {
      const Eigen::VectorXd q = random_joints(robot, rng);
      const Eigen::Isometry3d T = flange_pose(robot, q);
      const std::vector<Eigen::VectorXd> solutions = inverse_kinematics(robot, T, zeros(robot), zeros(robot));
      ASSERT_FALSE(solutions.empty()) << robot.name << " q = " << q.transpose();
      EXPECT_LT(distance_to_nearest(solutions, q), 1e-9) << robot.name << " q = " << q.transpose();
      expect_all_reproduce(robot, solutions, T, zeros(robot));
    }
  }
}

TEST(InverseKinematics, ClosedFormCoversTheWholeFamily) {
  // Arms of the same structure with other numbers: a shoulder offset a1,
  // lateral offsets d2, d3, axis 3 flipped (alpha2 = pi), a twisted forearm,
  // a flange frame off axis 6 and a base frame off the world axes.
  RobotModel arm = irb120();
  arm.name = "IRB 120 variant";
  arm.joints[0].a_mm = 30;
  arm.joints[1].d_mm = 40;
  arm.joints[1].alpha_rad = M_PI;
  arm.joints[2].d_mm = -25;
  arm.joints[2].alpha_rad = 1.1;
  arm.joints[3].alpha_rad = -0.9;
  arm.joints[4].alpha_rad = 1.3;
  arm.joints[5].alpha_rad = 0.4;
  arm.T_base_link0 = Eigen::Translation3d(100, -50, 20) * Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized());
  arm.T_linkN_flange = Eigen::Translation3d(5, 10, 60) * Eigen::AngleAxisd(-0.7, Eigen::Vector3d(0, 1, 1).normalized());
  RobotModel puma = puma560_mdh();
  puma.joints[0].alpha_rad = 0.2;  // modified DH: a non-trivial link 0 moves into the base frame
  puma.joints[0].a_mm = 15;
  puma.T_linkN_flange = Eigen::Translation3d(0, 0, 56.25) * Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX());
  std::mt19937 rng(13);
  for (const RobotModel& robot : {arm, puma}) {
    ASSERT_TRUE(has_closed_form_ik(robot)) << robot.name;
    for (int trial = 0; trial < 100; ++trial) {
      const Eigen::VectorXd q = random_joints(robot, rng);
      const Eigen::Isometry3d T = flange_pose(robot, q);
      const auto solutions = inverse_kinematics(robot, T, zeros(robot), zeros(robot));
      EXPECT_LT(distance_to_nearest(solutions, q), 1e-9) << robot.name << " q = " << q.transpose();
      expect_all_reproduce(robot, solutions, T, zeros(robot));
    }
  }
}

TEST(InverseKinematics, Irb120GenericPoseHasEightSolutionsBeforeLimits) {
  const RobotModel robot = irb120();
  IkOptions ignore_limits;
  ignore_limits.enforce_limits = false;
  std::mt19937 rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::VectorXd q = random_joints(robot, rng);
    const Eigen::Isometry3d T = flange_pose(robot, q);
    const auto solutions = inverse_kinematics(robot, T, zeros(robot), zeros(robot), ignore_limits);
    ASSERT_EQ(solutions.size(), 8u) << "q = " << q.transpose();
    expect_all_reproduce(robot, solutions, T, zeros(robot), false);
    for (std::size_t a = 0; a < solutions.size(); ++a) {
      EXPECT_TRUE((solutions[a].array().abs() <= M_PI).all());
      for (std::size_t b = a + 1; b < solutions.size(); ++b) {
        EXPECT_GT((solutions[a] - solutions[b]).cwiseAbs().maxCoeff(), 1e-3);
      }
    }
  }
}

TEST(InverseKinematics, WideJointRangeYieldsWrappedCopies) {
  // IRB 120 axis 6 spans +-400 deg: q6 = 0.3 is reachable also as 0.3 +- 2 pi.
  const RobotModel robot = irb120();
  Eigen::VectorXd q(6);
  q << 0.2, 0.3, -0.4, 0.5, 0.6, 0.3;
  const auto solutions = inverse_kinematics(robot, flange_pose(robot, q), zeros(robot), q);
  ASSERT_FALSE(solutions.empty());
  EXPECT_LT((solutions.front() - q).cwiseAbs().maxCoeff(), 1e-9);  // sorted: the seed itself comes first
  for (const double shift : {2 * M_PI, -2 * M_PI}) {
    Eigen::VectorXd wrapped = q;
    wrapped[5] += shift;
    EXPECT_LT(distance_to_nearest(solutions, wrapped), 1e-9) << shift;
  }
}

TEST(InverseKinematics, LimitsRemoveSolutions) {
  // Restricting axis 1 to [-0.5, 0.5] keeps only the shoulder-forward branches.
  RobotModel robot = irb120();
  robot.joints[0].min_rad = -0.5;
  robot.joints[0].max_rad = 0.5;
  Eigen::VectorXd q(6);
  q << 0.1, 0.2, 0.1, 0.4, 0.7, -0.2;
  const auto solutions = inverse_kinematics(robot, flange_pose(robot, q), zeros(robot), q);
  ASSERT_FALSE(solutions.empty());
  for (const auto& s : solutions) EXPECT_NEAR(s[0], q[0], 1e-9);
}

TEST(InverseKinematics, UnreachablePoseHasNoSolution) {
  for (const RobotModel& robot : {irb120(), puma560_mdh(), ur5()}) {
    Eigen::Isometry3d T = flange_pose(robot, zeros(robot));
    T.translation() += Eigen::Vector3d(2000, 0, 0);
    EXPECT_TRUE(inverse_kinematics(robot, T, zeros(robot), zeros(robot)).empty()) << robot.name;
    EXPECT_FALSE(nearest_inverse_kinematics(robot, T, zeros(robot), zeros(robot)).has_value()) << robot.name;
  }
}

TEST(InverseKinematics, WristSingularityKeepsTheSeedsAxis4) {
  for (const RobotModel& robot : {irb120(), puma560_mdh()}) {
    Eigen::VectorXd q(6);
    q << 0.3, -0.2, 0.4, 0.7, 0.0, -0.5;  // q5 = 0: axes 4 and 6 aligned
    const Eigen::Isometry3d T = flange_pose(robot, q);
    const auto solutions = inverse_kinematics(robot, T, zeros(robot), q);
    ASSERT_FALSE(solutions.empty()) << robot.name;
    EXPECT_LT((solutions.front() - q).cwiseAbs().maxCoeff(), 1e-9) << robot.name;
    expect_all_reproduce(robot, solutions, T, zeros(robot));
  }
}

TEST(InverseKinematics, ShoulderSingularityKeepsTheSeedsAxis1) {
  // Wrist centre on axis 1 (0, 0, 690): every q1 works; the seed's is kept.
  const RobotModel robot = irb120();
  const Eigen::Vector3d p_wrist(0, 0, 690);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(2.0, Eigen::Vector3d(0.2, 1, 0.4).normalized()).toRotationMatrix();
  T.translation() = p_wrist + 72.0 * T.linear().col(2);  // the flange is d6 = 72 mm along axis 6 from the wrist
  Eigen::VectorXd seed = zeros(robot);
  seed[0] = 0.4;
  const auto solutions = inverse_kinematics(robot, T, zeros(robot), seed);
  ASSERT_FALSE(solutions.empty());
  expect_all_reproduce(robot, solutions, T, zeros(robot));
  for (const auto& s : solutions) EXPECT_NEAR(s[0], 0.4, 1e-12);
}

TEST(InverseKinematics, HonoursZeroOffsets) {
  std::mt19937 rng(17);
  for (const RobotModel& robot : {irb120(), puma560_mdh(), ur5()}) {
    Eigen::VectorXd delta(6);
    delta << 0.01, -0.02, 0.015, -0.03, 0.02, 0.025;
    for (int trial = 0; trial < 10; ++trial) {
      const Eigen::VectorXd q = random_joints(robot, rng);
      const Eigen::Isometry3d T = flange_pose(robot, q, delta);
      const auto solutions = inverse_kinematics(robot, T, delta, q);
      ASSERT_FALSE(solutions.empty()) << robot.name;
      EXPECT_LT((solutions.front() - q).cwiseAbs().maxCoeff(), 1e-9) << robot.name;
      expect_all_reproduce(robot, solutions, T, delta);
      // Ignoring the offsets lands elsewhere: the offsets are really used.
      EXPECT_GT((flange_pose(robot, solutions.front()).translation() - T.translation()).norm(), 1.0);
    }
  }
}

TEST(ReachBound, HoldsEveryPostureAndIsReachedAtFullStretch) {
  // Sampled postures of every test arm (DH, MDH, and the UR5 as a general
  // chain) keep the flange and a laser-like point inside the bound.
  RobotModel seven = irb120();
  seven.joints.push_back(JointDh{50, 0, M_PI / 2, 0, -3, 3});
  std::mt19937 rng(31);
  const Eigen::Vector3d point(5.0, 40.0, 30.0);
  for (const RobotModel& robot : {irb120(), puma560_mdh(), ur5(), to_general_chain(ur5()), seven}) {
    const ReachBound flange = reach_bound(robot), laser = reach_bound(robot, point);
    double nearest_flange = INFINITY;
    for (int trial = 0; trial < 2000; ++trial) {
      const Eigen::Isometry3d T = flange_pose(robot, random_joints(robot, rng));
      EXPECT_TRUE(flange.contains(T.translation(), 1e-9)) << robot.name;
      EXPECT_TRUE(laser.contains(T * point, 1e-9)) << robot.name;
      nearest_flange = std::min(nearest_flange, flange.radius_mm - (T.translation() - flange.centre_base).norm());
    }
    EXPECT_GT(flange.radius_mm, 300.0) << robot.name;
    EXPECT_LT(nearest_flange, 0.5 * flange.radius_mm) << robot.name << ": the bound is far from any posture";
  }
  // A planar three-link arm stretched straight reaches the bound exactly,
  // and the IK still solves that pose from a nearby seed.
  RobotModel planar;
  planar.name = "planar";
  planar.joints = {JointDh{0, 100, 0, 0, -3, 3}, JointDh{0, 80, 0, 0, -3, 3}, JointDh{0, 60, 0, 0, -3, 3}};
  const Eigen::VectorXd stretched = Eigen::VectorXd::Zero(3);
  const Eigen::Isometry3d T = flange_pose(planar, stretched);
  const ReachBound planar_reach = reach_bound(planar);
  EXPECT_NEAR((T.translation() - planar_reach.centre_base).norm(), planar_reach.radius_mm, 1e-12);
  EXPECT_NEAR(planar_reach.radius_mm, 240.0, 1e-12);
  EXPECT_FALSE(inverse_kinematics(planar, T, stretched, stretched).empty());
  Eigen::Isometry3d beyond = T;
  beyond.translation().x() += 1e-3;
  EXPECT_TRUE(inverse_kinematics(planar, beyond, stretched, Eigen::VectorXd::Constant(3, 0.1)).empty());
}

TEST(InverseKinematics, Ur5NumericConvergesToTheTruthFromNearbySeed) {
  // Seeded within 0.3 rad per joint of a well-conditioned truth, damped least squares finds it.
  const RobotModel robot = ur5();
  ASSERT_FALSE(has_closed_form_ik(robot));
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> near(-0.3, 0.3);
  for (int trial = 0; trial < 30; ++trial) {
    Eigen::VectorXd q;
    do {
      q = random_joints(robot, rng).unaryExpr([](double a) { return std::remainder(a, 2 * M_PI); });
    } while (conditioning(robot, q) < 0.1);  // away from singularities, one nearest solution
    Eigen::VectorXd seed = q;
    for (int i = 0; i < 6; ++i) seed[i] += near(rng);
    const Eigen::Isometry3d T = flange_pose(robot, q);
    const auto solutions = inverse_kinematics(robot, T, zeros(robot), seed);
    ASSERT_FALSE(solutions.empty()) << "q = " << q.transpose();
    EXPECT_LT((solutions.front() - q).cwiseAbs().maxCoeff(), 1e-9) << "q = " << q.transpose();
    expect_all_reproduce(robot, solutions, T, zeros(robot));
  }
}

TEST(InverseKinematics, NumericHandlesRedundantAndDeficientArms) {
  // 7 joints: the IRB 120 with an extra roll joint before the flange.
  RobotModel seven = irb120();
  seven.name = "7-joint";
  seven.joints.push_back(JointDh{50, 0, M_PI / 2, 0, -3, 3});
  // 5 joints: the IRB 120 without axis 4.
  RobotModel five = irb120();
  five.name = "5-joint";
  five.joints.erase(five.joints.begin() + 3);
  std::mt19937 rng(29);
  for (const RobotModel& robot : {seven, five}) {
    ASSERT_FALSE(has_closed_form_ik(robot));
    for (int trial = 0; trial < 5; ++trial) {
      const Eigen::VectorXd q = random_joints(robot, rng);
      const Eigen::Isometry3d T = flange_pose(robot, q);
      const auto solutions = inverse_kinematics(robot, T, zeros(robot), zeros(robot));
      ASSERT_FALSE(solutions.empty()) << robot.name << " q = " << q.transpose();
      expect_all_reproduce(robot, solutions, T, zeros(robot));
    }
  }
  // A 5-joint arm cannot tilt the flange arbitrarily: a pose off its reachable set has no solution.
  Eigen::VectorXd q = Eigen::VectorXd::Constant(5, 0.3);
  Eigen::Isometry3d T = flange_pose(five, q);
  T.linear() = T.linear() * Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_TRUE(inverse_kinematics(five, T, zeros(five), q).empty());
}

TEST(InverseKinematics, MisuseThrows) {
  const RobotModel robot = irb120();
  const Eigen::Isometry3d T = flange_pose(robot, zeros(robot));
  EXPECT_THROW(inverse_kinematics(robot, T, Eigen::VectorXd::Zero(5), zeros(robot)), std::invalid_argument);
  EXPECT_THROW(inverse_kinematics(robot, T, zeros(robot), Eigen::VectorXd::Zero(7)), std::invalid_argument);
  Eigen::VectorXd bad_seed = zeros(robot);
  bad_seed[2] = NAN;
  EXPECT_THROW(inverse_kinematics(robot, T, zeros(robot), bad_seed), std::invalid_argument);
  IkOptions bad;
  bad.position_tolerance_mm = 0;
  EXPECT_THROW(inverse_kinematics(robot, T, zeros(robot), zeros(robot), bad), std::invalid_argument);
}

// --- The beam, roll free: beam_inverse_kinematics ---------------------------

namespace {

LaserBeam test_laser() {
  LaserBeam laser;
  laser.origin_flange_mm = Eigen::Vector3d(0.0, 40.0, 30.0);
  laser.direction_flange = Eigen::Vector3d(0.1, -0.05, 1.0).normalized();
  return laser;
}

// The beam at q by forward kinematics: the light leaves the laser's origin
// along its direction.
Ray<double> beam_at(const RobotModel& robot, const LaserBeam& laser, const Eigen::VectorXd& q,
                    const Eigen::VectorXd& delta) {
  const Eigen::Isometry3d T = flange_pose(robot, q, delta);
  return {T * laser.origin_flange_mm, T.linear() * laser.direction_flange};
}

// Each solution's beam, by forward kinematics, leaves `distance` before the
// line's point along the line's direction.
void expect_on_beam(const RobotModel& robot, const LaserBeam& laser, const std::vector<Eigen::VectorXd>& solutions,
                    const Ray<double>& line, double distance, const Eigen::VectorXd& delta) {
  for (const Eigen::VectorXd& s : solutions) {
    ASSERT_TRUE(s.allFinite());
    const Ray<double> b = beam_at(robot, laser, s, delta);
    EXPECT_LT((b.origin - (line.origin - distance * line.direction)).norm(), 1e-7) << robot.name << " " << s.transpose();
    EXPECT_LT(b.direction.cross(line.direction).norm(), 1e-9) << robot.name << " " << s.transpose();
    EXPECT_GT(b.direction.dot(line.direction), 0.0) << robot.name;
    EXPECT_TRUE(robot.within_limits(s)) << robot.name << " " << s.transpose();
  }
}

}  // namespace

TEST(BeamInverseKinematics, FiveJointArmReachesBeamsItsPoseIkCannot) {
  // The IRB 120 without axis 4 reaches a given flange pose only on a
  // 5-dimensional set, so a beam at an arbitrary roll is almost never a
  // reachable pose; the beam itself (five conditions) is.
  RobotModel five = irb120();
  five.name = "5-joint";
  five.joints.erase(five.joints.begin() + 3);
  const LaserBeam laser = test_laser();
  std::mt19937 rng(41);
  for (int trial = 0; trial < 8; ++trial) {
    const Eigen::VectorXd q = random_joints(five, rng);
    const Ray<double> b = beam_at(five, laser, q, zeros(five));
    const double distance = 150.0;
    const Ray<double> line{b.origin + distance * b.direction, b.direction};
    // Rolled by 0.3 rad about the beam: a flange pose the arm does not reach.
    const Eigen::Isometry3d rolled = flange_pose_on_line(laser, line, distance, 0.3);
    EXPECT_TRUE(inverse_kinematics(five, rolled, zeros(five), q).empty());
    Eigen::VectorXd seed = q;
    seed.array() += 0.05;
    const auto solutions = beam_inverse_kinematics(five, laser, line, distance, zeros(five), seed);
    ASSERT_FALSE(solutions.empty()) << "q = " << q.transpose();
    expect_on_beam(five, laser, solutions, line, distance, zeros(five));
    EXPECT_LT(distance_to_nearest(solutions, q), 1e-6) << "the generating joints are among the solutions";
  }
}

TEST(BeamInverseKinematics, SixJointSolutionsAreOnTheBeamAtSomeRollWithOffsets) {
  // For a six-joint arm every roll is reachable; each solution, with the
  // offsets honoured, lies on the beam, and its flange pose is
  // flange_pose_on_line's pose at the roll roll_on_line reads from it.
  const RobotModel robot = irb120();
  const LaserBeam laser = test_laser();
  Eigen::VectorXd delta(6);
  delta << 0.002, -0.003, 0.0025, -0.004, 0.003, -0.0035;
  std::mt19937 rng(43);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd q = random_joints(robot, rng);
    const Ray<double> b = beam_at(robot, laser, q, delta);
    const Ray<double> line{b.origin + 200.0 * b.direction, b.direction};
    const auto solutions = beam_inverse_kinematics(robot, laser, line, 200.0, delta, q);
    ASSERT_FALSE(solutions.empty());
    expect_on_beam(robot, laser, solutions, line, 200.0, delta);
    EXPECT_LT(distance_to_nearest(solutions, q), 1e-6) << "the seed itself is a solution";
    for (const Eigen::VectorXd& s : solutions) {
      const Eigen::Isometry3d T = flange_pose(robot, s, delta);
      const Eigen::Isometry3d on_line = flange_pose_on_line(laser, line, 200.0, roll_on_line(laser, line, T));
      EXPECT_LT(position_gap_mm(on_line, T), 1e-6);
      EXPECT_LT(rotation_gap_rad(on_line, T), 1e-8);
    }
  }
}

TEST(BeamInverseKinematics, UnreachableBeamAndMisuse) {
  const RobotModel robot = irb120();
  const LaserBeam laser = test_laser();
  // A beam 3 m away: out of reach.
  const Ray<double> far{Eigen::Vector3d(3000, 0, 0), Eigen::Vector3d(0, 0, -1)};
  EXPECT_TRUE(beam_inverse_kinematics(robot, laser, far, 150.0, zeros(robot), zeros(robot)).empty());
  const Ray<double> bad_line{Eigen::Vector3d(400, 0, 0), Eigen::Vector3d(0, 0, -2)};
  EXPECT_THROW(beam_inverse_kinematics(robot, laser, bad_line, 150.0, zeros(robot), zeros(robot)), std::invalid_argument);
  LaserBeam bad_laser = laser;
  bad_laser.direction_flange = Eigen::Vector3d(0, 0, 0);
  EXPECT_THROW(beam_inverse_kinematics(robot, bad_laser, far, 150.0, zeros(robot), zeros(robot)), std::invalid_argument);
  EXPECT_THROW(beam_inverse_kinematics(robot, laser, far, NAN, zeros(robot), zeros(robot)), std::invalid_argument);
  EXPECT_THROW(beam_inverse_kinematics(robot, laser, far, 150.0, Eigen::VectorXd::Zero(5), zeros(robot)),
               std::invalid_argument);
}
