// Hand-eye calibration recovers a known T_flange_camera from synthetic views
// (exact and noisy corners) of a known fixture.
#include <random>

#include <gtest/gtest.h>

#include "pointcal/kinematics/transform.hpp"
#include "pointcal/vision/camera_geometry.hpp"
#include "pointcal/vision/hand_eye.hpp"
#include "vision_test_scenes.hpp"

namespace {

using namespace pointcal;

struct Scene {
  vision::CameraModel camera = test::test_camera();
  kinematics::Fixture fixture = test::four_tag_fixture();
  Eigen::Isometry3d T_flange_camera = kinematics::make_isometry(
      Eigen::Vector3d(35.0, -60.0, 25.0),
      Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d(0.3, -0.5, 0.8).normalized())));
  Eigen::Isometry3d T_base_fixture = kinematics::make_isometry(
      Eigen::Vector3d(450.0, 120.0, 80.0), Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())));

  /// Views from camera poses around the plate; the flange pose follows.
  std::vector<vision::HandEyeView> views(double noise_px, std::mt19937& rng) const {
    std::normal_distribution<double> noise(0.0, 1.0);
    std::vector<vision::HandEyeView> out;
    const double tilts[] = {0.0, 0.3, -0.25, 0.2, -0.35, 0.1};
    const double yaws[] = {0.0, 1.0, 2.2, -1.3, 0.6, -2.5};
    for (int i = 0; i < 6; ++i) {
      const Eigen::Isometry3d T_camera_fixture = test::looking_down(280.0 + 10 * i, tilts[i], yaws[i]);
      vision::HandEyeView view;
      view.T_base_flange = T_base_fixture * T_camera_fixture.inverse() * T_flange_camera.inverse();
      for (const auto& tag : fixture.tags) {
        vision::TagDetection d;
        d.id = tag.id;
        const auto corners = tag.corners_fixture_mm();
        for (int k = 0; k < 4; ++k)
          d.corners_px[k] = *vision::project_fixture_point(camera, T_camera_fixture, corners[k]) +
                            noise_px * Eigen::Vector2d(noise(rng), noise(rng));
        view.detections.push_back(d);
      }
      out.push_back(view);
    }
    return out;
  }
};

double rotation_error_rad(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

TEST(HandEye, ExactViewsRecoverTheMount) {
  Scene scene;
  std::mt19937 rng(1);
  const auto result = vision::calibrate_hand_eye(scene.camera, scene.fixture, scene.views(0.0, rng));
  ASSERT_TRUE(result.converged);
  EXPECT_EQ(result.views_used.size(), 6u) << (result.messages.empty() ? "" : result.messages[0]);
  EXPECT_LT((result.T_flange_camera.translation() - scene.T_flange_camera.translation()).norm(), 1e-6);
  EXPECT_LT(rotation_error_rad(result.T_flange_camera, scene.T_flange_camera), 1e-9);
  EXPECT_LT((result.T_base_fixture.translation() - scene.T_base_fixture.translation()).norm(), 1e-6);
}

TEST(HandEye, NoisyViewsRecoverTheMountWithinItsSigma) {
  Scene scene;
  std::mt19937 rng(2);
  const auto result = vision::calibrate_hand_eye(scene.camera, scene.fixture, scene.views(0.1, rng));
  ASSERT_TRUE(result.converged);
  EXPECT_NEAR(result.reprojection_rms_px, 0.1 * std::sqrt(2.0), 0.05);
  const double dt_mm = (result.T_flange_camera.translation() - scene.T_flange_camera.translation()).norm();
  const double sigma_t_mm = std::sqrt(result.covariance.bottomRightCorner<3, 3>().trace());
  EXPECT_LT(dt_mm, 4 * sigma_t_mm);
  EXPECT_LT(dt_mm, 0.5);
  EXPECT_LT(rotation_error_rad(result.T_flange_camera, scene.T_flange_camera), 2e-3);
  // The joint refinement is at least as good as Park's closed form on the same data.
  const double park_mm = (result.T_flange_camera_park.translation() - scene.T_flange_camera.translation()).norm();
  EXPECT_LE(dt_mm, park_mm + 1e-9);
}

TEST(HandEye, TooFewViewsIsMisuse) {
  Scene scene;
  std::mt19937 rng(3);
  auto views = scene.views(0.0, rng);
  views.resize(2);
  EXPECT_THROW(vision::calibrate_hand_eye(scene.camera, scene.fixture, views), std::invalid_argument);
}

}  // namespace
