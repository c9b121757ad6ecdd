// The planner's poses checked by independent means: beam tracing through the
// nominal optics (zero readings = the laser on the ideal line), direct
// projection of the PSD into the camera, FK for clearance and limits.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "pointcal/kinematics/beam_optics.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/target_geometry.hpp"
#include "pointcal/servo/pose_planner.hpp"
#include "pointcal/vision/camera_geometry.hpp"
#include "cell_builder.hpp"

namespace {

using namespace pointcal;

servo::PosePlanOptions small_plan() {
  servo::PosePlanOptions o;
  o.poses_per_target = {{"A", 5}, {"B", 5}, {"P", 4}};
  return o;
}

// The nominal beam at the pose's joints, traced by forward kinematics,
// crosses every PSD of its chain at the centre, with the laser's origin
// distance_mm before the first (within the planner's default range).
void expect_beam_centred(const servo::CellModel& cell, const Eigen::Isometry3d& T_base_fixture,
                         const servo::PlannedPose& pose) {
  const auto& target = cell.fixture.targets[static_cast<std::size_t>(pose.target_index)];
  ASSERT_EQ(pose.target, target.id);
  const Eigen::Isometry3d T_base_flange = kinematics::flange_pose(cell.robot, pose.joints);
  kinematics::Ray<double> ray{T_base_flange * cell.laser.origin_flange_mm,
                              T_base_flange.linear() * cell.laser.direction_flange};
  std::vector<Eigen::Isometry3d> frames;
  for (const auto& id : target.chain)
    frames.push_back(T_base_fixture * cell.fixture.psds[cell.fixture.psd_index(id)].T_fixture_psd);
  std::vector<Eigen::Vector2d> readings(frames.size());
  std::vector<Eigen::Vector3d> points(frames.size());
  ASSERT_EQ(kinematics::trace_chain<double>(ray, frames, readings, points), static_cast<int>(frames.size()));
  for (const auto& r : readings) EXPECT_LT(r.norm(), 1e-6) << pose.target;
  const double distance = (frames[0].translation() - ray.origin).norm();
  EXPECT_NEAR(distance, pose.distance_mm, 1e-6);
  EXPECT_GE(distance, 110.0 - 1e-9);
  EXPECT_LE(distance, 200.0 + 1e-9);
  EXPECT_TRUE(cell.robot.within_limits(pose.joints));
}

TEST(ServoPosePlanner, EveryPoseCentresTheNominalBeamOnItsChain) {
  const auto cell = test::servo_cell();
  const auto T_base_fixture = test::servo_T_base_fixture();
  const auto plan = servo::plan_poses(cell, T_base_fixture, test::servo_view_joints(), small_plan());
  ASSERT_EQ(plan.poses.size(), 14u) << (plan.messages.empty() ? "" : plan.messages[0]);
  std::map<std::string, int> count;
  for (const auto& pose : plan.poses) {
    ++count[pose.target];
    expect_beam_centred(cell, T_base_fixture, pose);
  }
  EXPECT_EQ(count["A"], 5);
  EXPECT_EQ(count["B"], 5);
  EXPECT_EQ(count["P"], 4);
}

TEST(ServoPosePlanner, FiveJointArmIsPutOnTheBeamsWithTheRollFree) {
  // Five joints (base yaw, three parallel pitches, tool roll) reach a beam at
  // one roll only: the planner must solve for the beam, not for a flange
  // pose at a sampled roll (which it would almost never reach). With the
  // laser along the roll axis such an arm points only within the vertical
  // plane of its arm: the A and B beams of a level fixture (straight down)
  // are reachable, a P beam of a sampled cone direction is not.
  auto cell = test::servo_cell();
  const double h = M_PI / 2;
  cell.robot.name = "5-joint";
  cell.robot.joints = {kinematics::JointDh{290, 0, -h, 0, -2.88, 2.88}, kinematics::JointDh{0, 270, 0, -h, -1.92, 1.92},
                       kinematics::JointDh{0, 302, 0, 0, -2.5, 2.5}, kinematics::JointDh{0, 0, -h, 0, -2.5, 2.5},
                       kinematics::JointDh{72, 0, 0, 0, -6.98, 6.98}};
  cell.robot.T_linkN_flange = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_base_fixture = Eigen::Isometry3d::Identity();
  T_base_fixture.translation() = test::servo_T_base_fixture().translation();
  T_base_fixture.linear() = Eigen::AngleAxisd(0.25, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::VectorXd q_reference(5);
  q_reference << 0.2, 0.3, 0.9, 0.4, 0.5;
  const auto plan = servo::plan_poses(cell, T_base_fixture, q_reference, small_plan());
  std::map<std::string, int> count;
  for (const auto& pose : plan.poses) {
    ++count[pose.target];
    expect_beam_centred(cell, T_base_fixture, pose);
    // The roll reported is the one the joints give.
    const Eigen::Isometry3d T = kinematics::flange_pose_on_line(cell.laser, pose.line_base, pose.distance_mm,
                                                                pose.roll_rad, small_plan().roll_reference_base);
    EXPECT_LT((T.linear() - pose.T_base_flange.linear()).norm(), 1e-6) << pose.target;
    EXPECT_LT((T.translation() - pose.T_base_flange.translation()).norm(), 1e-6) << pose.target;
  }
  EXPECT_EQ(count["A"], 5) << (plan.messages.empty() ? "" : plan.messages[0]);
  EXPECT_EQ(count["B"], 5);
  EXPECT_EQ(count["P"], 0);
  ASSERT_EQ(plan.messages.size(), 1u);
  EXPECT_EQ(plan.messages[0], "target P: 0 of 4 poses planned (0 feasible candidates)");
}

TEST(ServoPosePlanner, PosesRespectLimitsClearanceAndCameraView) {
  const auto cell = test::servo_cell();
  const auto T_base_fixture = test::servo_T_base_fixture();
  auto options = small_plan();
  const auto plan = servo::plan_poses(cell, T_base_fixture, test::servo_view_joints(), options);
  ASSERT_FALSE(plan.poses.empty());
  for (const auto& pose : plan.poses) {
    for (int i = 0; i < 6; ++i) {
      EXPECT_GE(pose.joints[i], cell.robot.joints[i].min_rad + options.joint_limit_margin_rad);
      EXPECT_LE(pose.joints[i], cell.robot.joints[i].max_rad - options.joint_limit_margin_rad);
    }
    const Eigen::Isometry3d T_fixture_flange = T_base_fixture.inverse() * kinematics::flange_pose(cell.robot, pose.joints);
    const Eigen::Isometry3d T_fixture_camera = T_fixture_flange * cell.camera.T_flange_camera;
    EXPECT_GE(T_fixture_flange.translation().z(), options.clearance_mm);
    EXPECT_GE(T_fixture_camera.translation().z(), options.clearance_mm);
    const auto& psd = cell.fixture.psds[cell.fixture.psd_index(cell.fixture.targets[pose.target_index].chain[0])];
    const auto pixel = vision::project_fixture_point(cell.camera, T_fixture_camera.inverse(), psd.T_fixture_psd.translation());
    ASSERT_TRUE(pixel.has_value());
    EXPECT_GT(pixel->x(), 0);
    EXPECT_LT(pixel->x(), cell.camera.width_px);
    EXPECT_GT(pixel->y(), 0);
    EXPECT_LT(pixel->y(), cell.camera.height_px);
  }
}

TEST(ServoPosePlanner, PointTargetDirectionsLieInTheCone) {
  const auto cell = test::servo_cell();
  auto options = small_plan();
  options.poses_per_target = {{"A", 0}, {"B", 0}, {"P", 6}};
  const auto plan = servo::plan_poses(cell, test::servo_T_base_fixture(), test::servo_view_joints(), options);
  ASSERT_EQ(plan.poses.size(), 6u);
  int distinct_directions = 0;
  for (std::size_t i = 0; i < plan.poses.size(); ++i) {
    const double polar = std::acos(-plan.poses[i].direction_fixture.z());
    EXPECT_GE(polar, options.cone_min_rad - 1e-9);
    EXPECT_LE(polar, options.cone_max_rad + 1e-9);
    bool fresh = true;
    for (std::size_t j = 0; j < i; ++j)
      fresh = fresh && (plan.poses[j].direction_fixture - plan.poses[i].direction_fixture).norm() > 1e-6;
    distinct_directions += fresh;
  }
  EXPECT_GE(distinct_directions, 2);
}

TEST(ServoPosePlanner, PosesVaryDistanceRollAndBranch) {
  const auto cell = test::servo_cell();
  auto options = small_plan();
  options.poses_per_target = {{"A", 8}, {"B", 0}, {"P", 0}};
  const auto plan = servo::plan_poses(cell, test::servo_T_base_fixture(), test::servo_view_joints(), options);
  ASSERT_EQ(plan.poses.size(), 8u);
  double dmin = 1e9, dmax = -1e9, rmin = 1e9, rmax = -1e9;
  for (const auto& p : plan.poses) {
    dmin = std::min(dmin, p.distance_mm), dmax = std::max(dmax, p.distance_mm);
    rmin = std::min(rmin, p.roll_rad), rmax = std::max(rmax, p.roll_rad);
  }
  EXPECT_GT(dmax - dmin, 30.0);
  EXPECT_GT(rmax - rmin, 1.0);
}

TEST(ServoPosePlanner, TourIsShorterThanRandomOrders) {
  const auto cell = test::servo_cell();
  const auto q0 = test::servo_view_joints();
  const auto plan = servo::plan_poses(cell, test::servo_T_base_fixture(), q0, small_plan());
  auto tour = [&](const std::vector<std::size_t>& order) {
    double length = 0;
    Eigen::VectorXd at = q0;
    for (auto i : order) length += (plan.poses[i].joints - at).norm(), at = plan.poses[i].joints;
    return length;
  };
  std::vector<std::size_t> order(plan.poses.size());
  std::iota(order.begin(), order.end(), 0);
  const double planned = tour(order);
  std::mt19937 rng(3);
  double random_mean = 0;
  for (int k = 0; k < 20; ++k) {
    std::shuffle(order.begin(), order.end(), rng);
    random_mean += tour(order) / 20;
  }
  EXPECT_LT(planned, 0.7 * random_mean);
}

// The session re-plans each pose (plan_single_pose) under its refined
// fixture and laser-mount estimate. Poses at the edge of the workspace or of
// the image, planned on the nominal cell, would fail then: every planned pose
// of a wide P cone must survive a mount tilted by 0.6 deg and a fixture
// estimate 1 mm and 3 mrad off, on its own IK branch.
TEST(ServoPosePlanner, PlannedPosesSurviveTheRefinedEstimate) {
  const auto cell = test::servo_cell();
  const auto T_base_fixture = test::servo_T_base_fixture();
  servo::PosePlanOptions options;
  options.poses_per_target = {{"A", 6}, {"B", 6}, {"P", 30}};
  options.distance_min_mm = 100;
  options.distance_max_mm = 250;
  options.cone_max_rad = 0.6;
  options.cone_azimuths = 12;
  auto refined = cell;
  refined.laser.direction_flange = Eigen::Vector3d(0.008, -0.007, 1).normalized();
  refined.laser.origin_flange_mm += Eigen::Vector3d(0.5, -0.4, 0.3);
  Eigen::Isometry3d T_refined = T_base_fixture;
  T_refined.translation() += Eigen::Vector3d(0.6, -0.5, 0.6);
  T_refined.linear() = T_refined.linear() * Eigen::AngleAxisd(0.003, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  auto survivors = [&](const servo::PosePlanOptions& o, int* planned) {
    const auto plan = servo::plan_poses(cell, T_base_fixture, test::servo_view_joints(), o);
    *planned = static_cast<int>(plan.poses.size());
    int ok = 0;
    for (const auto& pose : plan.poses) {
      const auto again = servo::plan_single_pose(refined, T_refined, pose, pose.joints, o);
      if (again && (again->joints - pose.joints).cwiseAbs().maxCoeff() < 0.1) ++ok;
    }
    return ok;
  };
  int planned = 0;
  EXPECT_EQ(survivors(options, &planned), planned);
  EXPECT_GT(planned, 30);
  // The check has teeth: planned without the margin, some pose does not survive.
  servo::PosePlanOptions bare = options;
  bare.robust_rotation_rad = 0;
  bare.robust_translation_mm = 0;
  int planned_bare = 0;
  EXPECT_LT(survivors(bare, &planned_bare), planned_bare);
}

TEST(ServoPosePlanner, BadRequestsThrow) {
  const auto cell = test::servo_cell();
  auto options = small_plan();
  options.distance_min_mm = 300;
  EXPECT_THROW(servo::plan_poses(cell, test::servo_T_base_fixture(), test::servo_view_joints(), options),
               std::invalid_argument);
  EXPECT_THROW(servo::plan_poses(cell, test::servo_T_base_fixture(), Eigen::VectorXd::Zero(5), small_plan()),
               std::invalid_argument);
  options = small_plan();
  options.robust_rotation_rad = -0.01;
  EXPECT_THROW(servo::plan_poses(cell, test::servo_T_base_fixture(), test::servo_view_joints(), options),
               std::invalid_argument);
}

}  // namespace
