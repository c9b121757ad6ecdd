// The simulated world: readings against its own ground-truth geometry computed
// independently (FK + plane crossing by hand), limits, determinism, time.
#include <gtest/gtest.h>

#include <cmath>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/inverse_kinematics.hpp"
#include "pointcal/sim/scenario.hpp"

using namespace pointcal;

namespace {
const std::string kScenario = std::string(POINTCAL_SOURCE_DIR) + "/data/scenarios/irb120-dual-psd.yaml";

// Readings that put the true beam straight down (fixture -z) onto PSD1's drawn centre from `dist` mm.
Eigen::VectorXd aim_at_psd1(const sim::Scenario& s, const sim::World& w, double dist, double roll) {
  const auto& truth = w.truth();
  Eigen::Isometry3d T_fixture_flange = Eigen::Isometry3d::Identity();
  T_fixture_flange.linear() = (Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ())).toRotationMatrix();
  const Eigen::Vector3d psd1 = s.fixture.psds[0].T_fixture_psd.translation();
  T_fixture_flange.translation() = psd1 + Eigen::Vector3d(0, 0, dist) - T_fixture_flange.linear() * s.laser.origin_flange_mm;
  const auto q = kinematics::nearest_inverse_kinematics(truth.robot, truth.T_base_fixture * T_fixture_flange,
                                                        truth.joint_offsets_rad, s.session.view_joints[0]);
  EXPECT_TRUE(q.has_value()) << "unreachable at " << dist << " mm, roll " << roll;
  return q.value_or(s.session.view_joints[0]);
}
}  // namespace

TEST(SimWorld, DefaultScenarioLoadsAndTargetAIsReachableFrom100To250mm) {
  const sim::Scenario s = sim::load_scenario(kScenario);
  EXPECT_EQ(s.robot.joint_count(), 6);
  EXPECT_EQ(s.session.poses_per_target.size(), 3u);
  EXPECT_EQ(s.seed, 1u);
  auto world = sim::make_world(s);
  for (double dist : {100.0, 250.0})
    for (double roll : {-2.5, 0.0, 2.5}) aim_at_psd1(s, *world, dist, roll);
}

TEST(SimWorld, PsdReadingMatchesHandComputedCrossing) {
  const sim::Scenario s = sim::load_scenario(kScenario);
  auto world = sim::make_world(s);
  world->laser().set_on(true);
  world->arm().move_to(aim_at_psd1(s, *world, 150, 0.7));
  // Independent: true FK at the true joint variables, true laser, the true PSD1 plane, solved by hand.
  const auto& t = world->truth();
  const Eigen::Isometry3d T_base_flange = kinematics::flange_pose(t.robot, world->true_joint_variables());
  const Eigen::Vector3d o = T_base_flange * t.laser.origin_flange_mm;
  const Eigen::Vector3d d = T_base_flange.linear() * t.laser.direction_flange;
  const Eigen::Isometry3d T_base_psd1 = t.T_base_fixture * t.fixture.psds[0].T_fixture_psd;
  const Eigen::Vector3d n = T_base_psd1.linear().col(2);
  const double lambda = n.dot(T_base_psd1.translation() - o) / n.dot(d);
  const Eigen::Vector3d local = T_base_psd1.inverse() * (o + lambda * d);
  const auto ideal = world->ideal_psd_readings();

  ASSERT_TRUE(ideal.at("PSD1").has_value());
  EXPECT_NEAR(ideal.at("PSD1")->x_mm, local.x(), 1e-9);
  EXPECT_NEAR(ideal.at("PSD1")->y_mm, local.y(), 1e-9);
  // The nominal laser/offsets are wrong by ~1 mm and mrad: still on the 10 mm window, but off centre.
  EXPECT_LT(std::abs(local.x()), 5.0);
  EXPECT_GT(std::hypot(local.x(), local.y()), 0.05);
  // Noisy reading: within a few sigma of the ideal one.
  const auto noisy = world->psds().read();
  ASSERT_TRUE(noisy.at("PSD1").has_value());
  EXPECT_NEAR(noisy.at("PSD1")->x_mm, local.x(), 5 * 0.002 + 0.001);
  // Laser off: nothing lit.
  world->laser().set_on(false);
  for (const auto& [id, r] : world->psds().read()) EXPECT_FALSE(r.has_value()) << id;
}

TEST(SimWorld, MoveBeyondLimitsRefusedAndArmStays) {
  const sim::Scenario s = sim::load_scenario(kScenario);
  auto world = sim::make_world(s);
  const Eigen::VectorXd before = world->arm().read_joints();
  Eigen::VectorXd q = before;
  q[4] = s.robot.joints[4].max_rad + 1e-3;
  EXPECT_THROW(world->arm().move_to(q), std::invalid_argument);
  q = before;
  q[0] = std::nan("");
  EXPECT_THROW(world->arm().move_to(q), std::invalid_argument);
  EXPECT_THROW(world->arm().move_to(Eigen::VectorXd::Zero(5)), std::invalid_argument);
  EXPECT_EQ((world->arm().read_joints() - before).norm(), 0.0);
  EXPECT_EQ(world->motion_count().moves, 0);
}

TEST(SimWorld, MoveCostsTravelOverSpeedPlusSettle) {
  const sim::Scenario s = sim::load_scenario(kScenario);
  auto world = sim::make_world(s);
  Eigen::VectorXd q = world->arm().read_joints();
  q[1] += 0.5;
  q[3] -= 0.2;
  world->arm().move_to(q);
  EXPECT_EQ(world->motion_count().moves, 1);
  EXPECT_NEAR(world->motion_count().seconds, 0.5 / 1.0 + 0.3, 1e-9);  // README defaults
  // The true joints scatter about the reading by the repeatability only.
  const Eigen::VectorXd scatter = world->true_joint_variables() - world->readings() - s.truth.joint_offsets_rad;
  EXPECT_LT(scatter.cwiseAbs().maxCoeff(), 6e-5);
  EXPECT_GT(scatter.cwiseAbs().maxCoeff(), 0.0);
}

TEST(SimWorld, SameSeedSameReadingsAndImages) {
  const sim::Scenario s = sim::load_scenario(kScenario);
  auto run = [&](std::uint64_t seed) {
    sim::Scenario copy = s;
    copy.seed = seed;
    auto world = sim::make_world(copy);
    world->laser().set_on(true);
    world->arm().move_to(aim_at_psd1(copy, *world, 200, -1.0));
    const auto r = world->psds().read();
    return std::make_tuple(world->true_joint_variables(), r.at("PSD1")->x_mm, world->camera().grab(),
                           Eigen::Vector3d(world->truth().fixture.psds[1].T_fixture_psd.translation()));
  };
  const auto a = run(1), b = run(1), c = run(2);
  EXPECT_EQ((std::get<0>(a) - std::get<0>(b)).norm(), 0.0);
  EXPECT_EQ(std::get<1>(a), std::get<1>(b));
  EXPECT_EQ(cv::norm(std::get<2>(a), std::get<2>(b), cv::NORM_INF), 0.0);
  EXPECT_NE(std::get<1>(a), std::get<1>(c));
  EXPECT_NE((std::get<3>(a) - std::get<3>(c)).norm(), 0.0);  // manufacturing errors follow the seed
}

TEST(SimWorld, ManufacturingErrorsWithinTheirBounds) {
  const sim::Scenario s = sim::load_scenario(kScenario);
  const auto real = sim::manufactured_fixture(s.fixture, {}, 0.1, 0.5 * M_PI / 180, 7);
  for (std::size_t i = 0; i < real.psds.size(); ++i) {
    const Eigen::Isometry3d d = s.fixture.psds[i].T_fixture_psd.inverse() * real.psds[i].T_fixture_psd;
    EXPECT_LE(d.translation().head<2>().norm(), 0.1 + 1e-12);
    EXPECT_NEAR(d.translation().z(), 0.0, 1e-12);  // in the PSD's plane
    EXPECT_LE(Eigen::AngleAxisd(d.linear()).angle(), 0.5 * M_PI / 180 + 1e-12);
  }
  sim::PsdTruth given{"PSD2", Eigen::Isometry3d::Identity()};
  EXPECT_EQ(sim::manufactured_fixture(s.fixture, {given}, 0.1, 0.01, 7).psds[1].T_fixture_psd.matrix(),
            Eigen::Isometry3d::Identity().matrix());
  EXPECT_THROW(sim::manufactured_fixture(s.fixture, {{"PSD9", {}}}, 0.1, 0.01, 7), std::invalid_argument);
}
