// Fixture pose from tag corners on synthetic exact projections (the known pose
// is the reference), with noise (covariance against the Monte Carlo spread),
// outliers and the one-tag ambiguity.
#include <random>

#include <gtest/gtest.h>

#include "pointcal/kinematics/transform.hpp"
#include "pointcal/vision/camera_geometry.hpp"
#include "pointcal/vision/fixture_pose.hpp"
#include "pointcal/vision/pnp.hpp"
#include "vision_test_scenes.hpp"

namespace {

using namespace pointcal;

std::vector<vision::TagDetection> project_tags(const vision::CameraModel& camera, const kinematics::Fixture& fixture,
                                               const Eigen::Isometry3d& T_camera_fixture, double noise_px = 0.0,
                                               std::mt19937* rng = nullptr) {
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<vision::TagDetection> out;
  for (const auto& tag : fixture.tags) {
    vision::TagDetection d;
    d.id = tag.id;
    const auto corners = tag.corners_fixture_mm();
    for (int k = 0; k < 4; ++k) {
      d.corners_px[k] = *vision::project_fixture_point(camera, T_camera_fixture, corners[k]);
      if (rng) d.corners_px[k] += noise_px * Eigen::Vector2d(noise(*rng), noise(*rng));
    }
    d.centre_px = 0.25 * (d.corners_px[0] + d.corners_px[1] + d.corners_px[2] + d.corners_px[3]);
    d.decision_margin = 100;
    out.push_back(d);
  }
  return out;
}

double rotation_error_rad(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

TEST(FixturePose, ExactProjectionsRecoverThePlanarPose) {
  const auto camera = test::test_camera();
  const auto fixture = test::four_tag_fixture();
  const Eigen::Isometry3d T_true = test::looking_down();
  const auto pose = vision::estimate_fixture_pose(camera, fixture, project_tags(camera, fixture, T_true));
  ASSERT_EQ(pose.status, vision::PoseStatus::ok);
  EXPECT_LT((pose.T_camera_fixture.translation() - T_true.translation()).norm(), 1e-6);
  EXPECT_LT(rotation_error_rad(pose.T_camera_fixture, T_true), 1e-9);
  EXPECT_LT(pose.reprojection_rms_px, 1e-6);
  EXPECT_EQ(pose.tags_used, (std::vector<int>{0, 1, 2, 3}));
}

TEST(FixturePose, ExactProjectionsRecoverANonPlanarPose) {
  const auto camera = test::test_camera();
  const auto fixture = test::four_tag_fixture(/*raised=*/true);
  const Eigen::Isometry3d T_true = test::looking_down(260.0, -0.3, 2.0);
  const auto pose = vision::estimate_fixture_pose(camera, fixture, project_tags(camera, fixture, T_true));
  ASSERT_EQ(pose.status, vision::PoseStatus::ok);
  EXPECT_LT((pose.T_camera_fixture.translation() - T_true.translation()).norm(), 1e-6);
  EXPECT_LT(rotation_error_rad(pose.T_camera_fixture, T_true), 1e-9);
}

TEST(FixturePose, OneTagKeepsBothPlanarSolutions) {
  const auto camera = test::test_camera();
  auto fixture = test::four_tag_fixture();
  const Eigen::Isometry3d T_true = test::looking_down(300.0, 0.5, 0.1);
  auto detections = project_tags(camera, fixture, T_true);
  detections.resize(1);
  const auto pose = vision::estimate_fixture_pose(camera, fixture, detections);
  ASSERT_EQ(pose.status, vision::PoseStatus::ambiguous);
  ASSERT_TRUE(pose.T_camera_fixture_alternative);
  // The truth is one of the two; the other is a different pose that also fits.
  const double e0 = (pose.T_camera_fixture.translation() - T_true.translation()).norm() +
                    rotation_error_rad(pose.T_camera_fixture, T_true);
  const double e1 = (pose.T_camera_fixture_alternative->translation() - T_true.translation()).norm() +
                    rotation_error_rad(*pose.T_camera_fixture_alternative, T_true);
  EXPECT_LT(std::min(e0, e1), 1e-6);
  EXPECT_GT(rotation_error_rad(pose.T_camera_fixture, *pose.T_camera_fixture_alternative), 0.05);
}

TEST(FixturePose, ATagOffTheDrawingIsRejectedAsAnOutlier) {
  const auto camera = test::test_camera();
  auto fixture = test::four_tag_fixture();
  const Eigen::Isometry3d T_true = test::looking_down();
  // Tag 3 was glued 4 mm away from where the drawing says: its own corners
  // are a perfect square, but they disagree with the other three tags.
  auto moved = fixture;
  moved.tags[3].T_fixture_tag.translation() += Eigen::Vector3d(4.0, 0.0, 0.0);
  const auto detections = project_tags(camera, moved, T_true);
  const auto pose = vision::estimate_fixture_pose(camera, fixture, detections);
  ASSERT_EQ(pose.status, vision::PoseStatus::ok);
  EXPECT_EQ(pose.tags_used, (std::vector<int>{0, 1, 2}));
  ASSERT_EQ(pose.tags_rejected.size(), 1u);
  EXPECT_EQ(pose.tags_rejected[0].id, 3);
  EXPECT_LT((pose.T_camera_fixture.translation() - T_true.translation()).norm(), 1e-6);
}

TEST(FixturePose, ATagWhoseCornersAreNotASquareIsRejected) {
  const auto camera = test::test_camera();
  const auto fixture = test::four_tag_fixture();
  const Eigen::Isometry3d T_true = test::looking_down();
  auto detections = project_tags(camera, fixture, T_true);
  detections[1].corners_px[2] += Eigen::Vector2d(6.0, -4.0);  // a corner hidden, a wrong quad fitted
  const auto pose = vision::estimate_fixture_pose(camera, fixture, detections);
  ASSERT_EQ(pose.status, vision::PoseStatus::ok);
  EXPECT_EQ(pose.tags_used, (std::vector<int>{0, 2, 3}));
  EXPECT_LT((pose.T_camera_fixture.translation() - T_true.translation()).norm(), 1e-6);
}

TEST(FixturePose, TagsNotOnTheFixtureAreIgnoredAndNoTagsIsAStatus) {
  const auto camera = test::test_camera();
  const auto fixture = test::four_tag_fixture();
  auto detections = project_tags(camera, fixture, test::looking_down());
  for (auto& d : detections) d.id += 10;
  const auto pose = vision::estimate_fixture_pose(camera, fixture, detections);
  EXPECT_EQ(pose.status, vision::PoseStatus::no_tags);
  EXPECT_EQ(pose.tags_rejected.size(), 4u);
}

TEST(FixturePose, CovarianceMatchesTheSpreadOverNoisyTrials) {
  const auto camera = test::test_camera();
  const auto fixture = test::four_tag_fixture();
  const Eigen::Isometry3d T_true = test::looking_down();
  const double sigma_px = 0.2;
  vision::FixturePoseOptions options;
  options.corner_sigma_px = sigma_px;
  std::mt19937 rng(11);
  const int trials = 200;
  std::vector<Eigen::Matrix<double, 6, 1>> errors;
  Eigen::Matrix<double, 6, 6> predicted = Eigen::Matrix<double, 6, 6>::Zero();
  for (int i = 0; i < trials; ++i) {
    const auto pose = vision::estimate_fixture_pose(camera, fixture, project_tags(camera, fixture, T_true, sigma_px, &rng),
                                                    options);
    ASSERT_EQ(pose.status, vision::PoseStatus::ok);
    // The same perturbation the covariance is stated in: R_true = Exp(w) R_est, t_true = t_est + dt.
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = kinematics::rotation_vector(T_true.linear() * pose.T_camera_fixture.linear().transpose());
    e.tail<3>() = T_true.translation() - pose.T_camera_fixture.translation();
    errors.push_back(e);
    predicted = pose.covariance;
  }
  Eigen::Matrix<double, 6, 6> sample = Eigen::Matrix<double, 6, 6>::Zero();
  for (const auto& e : errors) sample += e * e.transpose();
  sample /= trials;
  for (int k = 0; k < 6; ++k) {
    const double ratio = std::sqrt(sample(k, k) / predicted(k, k));
    EXPECT_GT(ratio, 0.8) << "component " << k;
    EXPECT_LT(ratio, 1.25) << "component " << k;
  }
}

TEST(Pnp, FewerThanFourPointsIsMisuse) {
  vision::PointCorrespondences c;
  c.points_mm = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0)};
  c.pixels_px = {Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 0), Eigen::Vector2d(0, 1)};
  EXPECT_THROW(vision::solve_pnp_refined(test::test_camera(), c), std::invalid_argument);
}

}  // namespace
