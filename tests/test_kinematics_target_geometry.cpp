// The ideal beam of a target and the flange pose that puts the laser on a
// line, checked by tracing the beam through the chain (trace_chain) and
// against the V fixture's hand-worked geometry.
#include <gtest/gtest.h>

#include <cmath>

#include "aligned_poses.hpp"
#include "pointcal/kinematics/beam_optics.hpp"
#include "pointcal/kinematics/target_geometry.hpp"
#include "test_robots.hpp"

using namespace pointcal::kinematics;
using pointcal::test::dual_psd_fixture;

namespace {
// Readings of the chain for a ray in the fixture frame.
std::vector<Eigen::Vector2d> trace(const Fixture& f, const Target& t, const Ray<double>& ray) {
  std::vector<Eigen::Isometry3d> T_fixture_psd;
  for (const auto& id : t.chain) T_fixture_psd.push_back(f.psds[f.psd_index(id)].T_fixture_psd);
  std::vector<Eigen::Vector2d> readings(t.chain.size(), Eigen::Vector2d::Constant(1e9));
  std::vector<Eigen::Vector3d> points(t.chain.size());
  EXPECT_EQ(trace_chain<double>(ray, T_fixture_psd, readings, points), static_cast<int>(t.chain.size()));
  return readings;
}
}  // namespace

TEST(TargetGeometry, VFixtureTargetsComeStraightDown) {
  // The drawing's comment: A and B's beams travel along fixture -z.
  const Fixture f = dual_psd_fixture();
  const Ray<double> a = ideal_beam_fixture(f, f.targets[0]);
  const Ray<double> b = ideal_beam_fixture(f, f.targets[1]);
  EXPECT_NEAR((a.direction - Eigen::Vector3d(0, 0, -1)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((b.direction - Eigen::Vector3d(0, 0, -1)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((a.origin - Eigen::Vector3d(-40, 0, 20)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((b.origin - Eigen::Vector3d(40, 0, 20)).norm(), 0.0, 1e-12);
}

TEST(TargetGeometry, IdealBeamCrossesEveryChainCentreOnAGeneralFixture) {
  // A skewed fixture: PSDs at arbitrary poses facing each other roughly.
  Fixture f = dual_psd_fixture();
  f.psds[0].T_fixture_psd = make_isometry(
      Eigen::Vector3d(-35, 7, 18),
      Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 1, 0.1).normalized())));
  f.psds[1].T_fixture_psd = make_isometry(
      Eigen::Vector3d(42, -5, 25),
      Eigen::Quaterniond(Eigen::AngleAxisd(-0.9, Eigen::Vector3d(-0.1, 1, 0.3).normalized())));
  for (int t = 0; t < 2; ++t) {
    const Ray<double> line = ideal_beam_fixture(f, f.targets[t]);
    const Ray<double> start{line.origin - 120.0 * line.direction, line.direction};
    for (const auto& r : trace(f, f.targets[t], start)) EXPECT_LT(r.norm(), 1e-10) << f.targets[t].id;
  }
}

TEST(TargetGeometry, OnePsdChainTakesTheGivenDirection) {
  const Fixture f = dual_psd_fixture();
  EXPECT_THROW(ideal_beam_fixture(f, f.targets[2]), std::invalid_argument);
  const Eigen::Vector3d d(0.2, -0.1, -1.0);
  const Ray<double> line = ideal_beam_fixture(f, f.targets[2], d);
  EXPECT_NEAR((line.direction - d.normalized()).norm(), 0.0, 1e-15);
  const auto r = trace(f, f.targets[2], Ray<double>{line.origin - 200.0 * line.direction, line.direction});
  EXPECT_LT(r[0].norm(), 1e-10);
  // From behind PSD1's face (its normal is (1, 0, 1)/sqrt 2).
  EXPECT_THROW(ideal_beam_fixture(f, f.targets[2], Eigen::Vector3d(1, 0, 0.2)), std::invalid_argument);
  Target bad{"X", {"PSD9"}};
  EXPECT_THROW(ideal_beam_fixture(f, bad, d), std::invalid_argument);
}

TEST(TargetGeometry, FlangePoseOnLinePutsTheLaserOnTheLine) {
  const Fixture f = dual_psd_fixture();
  const Eigen::Isometry3d T_base_fixture = pointcal::test::default_T_base_fixture();
  LaserBeam laser = pointcal::test::default_laser();
  laser.direction_flange = Eigen::Vector3d(0.05, -0.02, 1).normalized();  // not along a flange axis
  for (int t = 0; t < 2; ++t) {
    const Ray<double> lf = ideal_beam_fixture(f, f.targets[t]);
    const Ray<double> lb{T_base_fixture * lf.origin, T_base_fixture.linear() * lf.direction};
    const double s = 173.0;
    const Eigen::Isometry3d T1 = flange_pose_on_line(laser, lb, s, 0.3);
    const Eigen::Isometry3d T2 = flange_pose_on_line(laser, lb, s, 1.1);
    for (const Eigen::Isometry3d* T : {&T1, &T2}) {
      const Eigen::Vector3d o = *T * laser.origin_flange_mm, u = T->linear() * laser.direction_flange;
      EXPECT_NEAR((o - (lb.origin - s * lb.direction)).norm(), 0.0, 1e-10);
      EXPECT_NEAR((u - lb.direction).norm(), 0.0, 1e-12);
      // Trace from the flange in the fixture frame: centred on every PSD.
      const Eigen::Isometry3d T_fixture_flange = T_base_fixture.inverse() * *T;
      const Ray<double> ray{T_fixture_flange * laser.origin_flange_mm,
                            T_fixture_flange.linear() * laser.direction_flange};
      for (const auto& r : trace(f, f.targets[t], ray)) EXPECT_LT(r.norm(), 1e-9);
    }
    // The two poses differ by the roll difference about the line.
    const Eigen::Matrix3d R = T2.linear() * T1.linear().transpose();
    const Eigen::AngleAxisd aa(R);
    EXPECT_NEAR(aa.angle(), 0.8, 1e-12);
    EXPECT_NEAR(std::abs(aa.axis().dot(lb.direction)), 1.0, 1e-12);
  }
}

TEST(TargetGeometry, FlangePoseOnLineTurnsByAboutTheMountChange) {
  // The session re-plans each pose with the refined mount: a mount tilted by
  // a small angle must turn the flange by about that angle, not by a jump of
  // the roll reference (a beam near flange z tilted more toward x than y used
  // to switch the reference from flange x to flange y: a 90 deg turn).
  const Fixture f = dual_psd_fixture();
  const Eigen::Isometry3d T_base_fixture = pointcal::test::default_T_base_fixture();
  const LaserBeam nominal = pointcal::test::default_laser();  // along flange z
  const Ray<double> lf = ideal_beam_fixture(f, f.targets[0]);
  const Ray<double> lb{T_base_fixture * lf.origin, T_base_fixture.linear() * lf.direction};
  for (const Eigen::Vector3d& tilted : {Eigen::Vector3d(0.010, -0.009, 1), Eigen::Vector3d(-0.009, 0.010, 1),
                                        Eigen::Vector3d(0.012, 0.0, 1), Eigen::Vector3d(0.0, -0.012, 1)}) {
    LaserBeam refined = nominal;
    refined.direction_flange = tilted.normalized();
    const double mount_angle = std::acos(refined.direction_flange.dot(nominal.direction_flange.normalized()));
    for (double roll : {-2.0, 0.0, 0.7, 3.0}) {
      const Eigen::Isometry3d T0 = flange_pose_on_line(nominal, lb, 180.0, roll);
      const Eigen::Isometry3d T1 = flange_pose_on_line(refined, lb, 180.0, roll);
      const double turn = Eigen::AngleAxisd(T0.linear().transpose() * T1.linear()).angle();
      // Tilting the beam by the mount angle while it stays on the line: the
      // flange turns by that angle, plus the second-order twist of the frame.
      EXPECT_LT(turn, 1.5 * mount_angle) << tilted.transpose() << " roll " << roll;
    }
  }
}

TEST(TargetGeometry, RollOnLineInvertsFlangePoseOnLine) {
  // roll_on_line(flange_pose_on_line(roll)) == roll for rolls all round and a
  // laser not along a flange axis; a flange pose turned about the line by
  // 0.4 rad (checked as the rotation between the two) reads 0.4 more.
  LaserBeam laser = pointcal::test::default_laser();
  laser.direction_flange = Eigen::Vector3d(0.05, -0.02, 1).normalized();
  const Ray<double> line{Eigen::Vector3d(390, 30, 80), Eigen::Vector3d(0.1, 0.2, -1).normalized()};
  const Eigen::Vector3d reference(0.3, 1, 0.1);
  for (double roll = -3.1; roll < 3.14; roll += 0.37) {
    const Eigen::Isometry3d T = flange_pose_on_line(laser, line, 150.0, roll, reference);
    EXPECT_NEAR(roll_on_line(laser, line, T, reference), roll, 1e-12);
    Eigen::Isometry3d turned = T;
    turned.linear() = Eigen::AngleAxisd(0.4, line.direction).toRotationMatrix() * T.linear();
    EXPECT_NEAR(std::remainder(roll_on_line(laser, line, turned, reference) - roll - 0.4, 2 * M_PI), 0.0, 1e-12);
  }
}

TEST(TargetGeometry, GeneratedDefaultCellPosesAreReachableAndAligned) {
  // aligned_records checks every pose crosses the centres to 1e-7 mm; here with no noise
  // the readings must be zero and the readings reproduce the true flange pose.
  pointcal::test::TrueWorld world{pointcal::test::irb120(), Eigen::VectorXd::Zero(6),
                                  pointcal::test::default_T_base_fixture(), dual_psd_fixture(),
                                  pointcal::test::default_laser()};
  world.delta_rad << 0.0, 2e-3, -1e-3, 3e-3, -2e-3, 1e-3;
  const auto specs = pointcal::test::random_pose_specs(world.fixture, {4, 4, 4}, 1);
  std::vector<Eigen::VectorXd> theta;
  const auto records = pointcal::test::aligned_records(world, specs, {0, 0, 0}, 2, &theta);
  ASSERT_EQ(records.size(), 12u);
  for (std::size_t i = 0; i < records.size(); ++i) {
    for (const auto& [id, reading] : records[i].psd) EXPECT_LT(std::hypot(reading.x_mm, reading.y_mm), 1e-7);
    EXPECT_LT((records[i].joints + world.delta_rad - theta[i]).norm(), 1e-15);
  }
}
