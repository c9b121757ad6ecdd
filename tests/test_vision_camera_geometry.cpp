// Camera geometry against OpenCV's own projection and undistortion (a second
// implementation) and against closed forms.
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "pointcal/vision/camera_geometry.hpp"
#include "vision_test_scenes.hpp"

namespace {

using namespace pointcal;

cv::Matx33d K(const vision::CameraModel& c) { return {c.fx_px, 0, c.cx_px, 0, c.fy_px, c.cy_px, 0, 0, 1}; }
std::vector<double> D(const vision::CameraModel& c) { return {c.distortion.begin(), c.distortion.end()}; }

TEST(CameraGeometry, ProjectionMatchesOpenCvProjectPoints) {
  const auto camera = test::test_camera();
  const Eigen::Isometry3d T_camera_fixture = test::looking_down();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> x(-100, 100), y(-70, 70), z(-5, 30);
  std::vector<cv::Point3d> points;
  std::vector<Eigen::Vector3d> eigen_points;
  for (int i = 0; i < 50; ++i) {
    eigen_points.emplace_back(x(rng), y(rng), z(rng));
    points.emplace_back(eigen_points.back().x(), eigen_points.back().y(), eigen_points.back().z());
  }
  cv::Mat R(3, 3, CV_64F), rvec, tvec = (cv::Mat_<double>(3, 1) << T_camera_fixture.translation().x(),
                                         T_camera_fixture.translation().y(), T_camera_fixture.translation().z());
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R.at<double>(r, c) = T_camera_fixture.linear()(r, c);
  cv::Rodrigues(R, rvec);
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, rvec, tvec, K(camera), D(camera), expected);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const auto pixel = vision::project_fixture_point(camera, T_camera_fixture, eigen_points[i]);
    ASSERT_TRUE(pixel);
    EXPECT_NEAR(pixel->x(), expected[i].x, 1e-9);
    EXPECT_NEAR(pixel->y(), expected[i].y, 1e-9);
  }
}

TEST(CameraGeometry, PointBehindCameraHasNoPixel) {
  const auto camera = test::test_camera();
  EXPECT_FALSE(vision::project_fixture_point(camera, Eigen::Isometry3d::Identity(), Eigen::Vector3d(0, 0, -10)));
}

TEST(CameraGeometry, UndistortionMatchesOpenCvAndInvertsProjection) {
  const auto camera = test::test_camera();
  std::vector<cv::Point2d> pixels;
  for (double u = 0; u < camera.width_px; u += 160)
    for (double v = 0; v < camera.height_px; v += 128) pixels.emplace_back(u + 0.3, v + 0.7);
  std::vector<cv::Point2d> normalized;
  // OpenCV's iterative undistortion, run to convergence.
  cv::undistortPoints(pixels, normalized, K(camera), D(camera), cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-15));
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    const Eigen::Vector2d pixel(pixels[i].x, pixels[i].y);
    const Eigen::Vector2d xy = vision::normalized_from_pixel(camera, pixel);
    EXPECT_NEAR(xy.x(), normalized[i].x, 1e-8);
    EXPECT_NEAR(xy.y(), normalized[i].y, 1e-8);
    // Round trip: the ray through the pixel projects back onto it.
    const Eigen::Vector3d ray = vision::pixel_ray_camera(camera, pixel);
    EXPECT_NEAR(ray.norm(), 1.0, 1e-12);
    const Eigen::Vector2d back = vision::project_camera_point(camera, Eigen::Vector3d(250.0 * ray));
    EXPECT_NEAR((back - pixel).norm(), 0.0, 1e-9);
  }
}

TEST(CameraGeometry, RayPlaneIntersectionClosedForm) {
  // The plane z = 10 met by a ray from the origin along (1, 2, 2)/3 at s = 15.
  const auto hit = vision::intersect_ray_plane(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 2, 2),
                                               Eigen::Vector3d(0, 0, 10), Eigen::Vector3d(0, 0, 1));
  ASSERT_TRUE(hit);
  EXPECT_NEAR((*hit - Eigen::Vector3d(5, 10, 10)).norm(), 0.0, 1e-12);
  EXPECT_FALSE(vision::intersect_ray_plane(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 0),
                                           Eigen::Vector3d(0, 0, 10), Eigen::Vector3d(0, 0, 1)));
  EXPECT_FALSE(vision::intersect_ray_plane(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, -1),
                                           Eigen::Vector3d(0, 0, 10), Eigen::Vector3d(0, 0, 1)));
}

TEST(CameraGeometry, PixelBackProjectsOntoThePlateWhereThePointWas) {
  const auto camera = test::test_camera();
  const Eigen::Isometry3d T_camera_fixture = test::looking_down();
  const Eigen::Vector3d p_fixture(37.0, -21.0, 0.0);
  const auto pixel = vision::project_fixture_point(camera, T_camera_fixture, p_fixture);
  ASSERT_TRUE(pixel);
  const auto back = vision::pixel_on_plane_fixture(camera, T_camera_fixture, *pixel);
  ASSERT_TRUE(back);
  EXPECT_NEAR((*back - p_fixture).norm(), 0.0, 1e-7);
  // A raised, tilted plane (a PSD face): its own z = 0.
  Eigen::Isometry3d T_fixture_plane = Eigen::Isometry3d::Identity();
  T_fixture_plane.translation() = Eigen::Vector3d(-40, 0, 20);
  T_fixture_plane.linear() = Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d q_fixture = T_fixture_plane * Eigen::Vector3d(2.0, -3.0, 0.0);
  const auto q_pixel = vision::project_fixture_point(camera, T_camera_fixture, q_fixture);
  ASSERT_TRUE(q_pixel);
  const auto q_back = vision::pixel_on_plane_fixture(camera, T_camera_fixture, *q_pixel, T_fixture_plane);
  ASSERT_TRUE(q_back);
  EXPECT_NEAR((*q_back - q_fixture).norm(), 0.0, 1e-7);
}

TEST(CameraGeometry, InvalidCameraIsRejected) {
  auto camera = test::test_camera();
  camera.fx_px = 0;
  EXPECT_THROW(vision::validate_camera(camera), std::invalid_argument);
  camera = test::test_camera();
  camera.distortion[1] = std::nan("");
  EXPECT_THROW(vision::validate_camera(camera), std::invalid_argument);
}

}  // namespace
