// The rendered camera image against independent references: libapriltag's
// detector must find every tag with the right id and its corners where
// OpenCV's projectPoints puts the drawn corners; laser spots' centroids at
// the projection of their 3-D points.
#include <gtest/gtest.h>

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pointcal/sim/camera_renderer.hpp"
#include "test_sim_common.hpp"

using namespace pointcal;
using pointcal::sim::CameraRenderer;
using pointcal::sim::LaserSpot;
using pointcal::sim::RenderOptions;

namespace {

cv::Point2d project(const vision::CameraModel& camera, const Eigen::Isometry3d& T_camera_fixture,
                    const Eigen::Vector3d& p_fixture) {
  const Eigen::Vector3d p = T_camera_fixture * p_fixture;
  std::vector<cv::Point3d> object{{p.x(), p.y(), p.z()}};
  std::vector<cv::Point2d> image;
  const cv::Matx33d K(camera.fx_px, 0, camera.cx_px, 0, camera.fy_px, camera.cy_px, 0, 0, 1);
  std::vector<double> dist(camera.distortion.begin(), camera.distortion.end());
  cv::projectPoints(object, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, dist, image);
  return image[0];
}

struct Detection {
  int id;
  std::array<cv::Point2d, 4> corners;  // libapriltag's order, shifted to OpenCV's pixel convention
};

std::vector<Detection> detect(const cv::Mat& image) {
  apriltag_family_t* family = tag36h11_create();
  apriltag_detector_t* detector = apriltag_detector_create();
  apriltag_detector_add_family(detector, family);
  detector->quad_decimate = 1.0;
  detector->refine_edges = 1;
  detector->nthreads = 1;
  image_u8_t im{image.cols, image.rows, static_cast<int32_t>(image.step[0]), image.data};
  zarray_t* found = apriltag_detector_detect(detector, &im);
  std::vector<Detection> out;
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* det;
    zarray_get(found, i, &det);
    Detection d{det->id, {}};
    for (int k = 0; k < 4; ++k) d.corners[k] = cv::Point2d(det->p[k][0] - 0.5, det->p[k][1] - 0.5);
    out.push_back(d);
  }
  apriltag_detections_destroy(found);
  apriltag_detector_destroy(detector);
  tag36h11_destroy(family);
  return out;
}

double bilinear(const cv::Mat& image, const cv::Point2d& p) {
  const int u = static_cast<int>(std::floor(p.x)), v = static_cast<int>(std::floor(p.y));
  const double a = p.x - u, b = p.y - v;
  auto at = [&](int r, int c) { return static_cast<double>(image.at<std::uint8_t>(r, c)); };
  return (1 - b) * ((1 - a) * at(v, u) + a * at(v, u + 1)) + b * ((1 - a) * at(v + 1, u) + a * at(v + 1, u + 1));
}

// libapriltag 3.3's own corners scatter by ~0.2 px even on exact images, so
// the reference measurement refines them independently: sub-pixel edge
// points along each side (the step's area integral, unbiased for a symmetric
// blur), undistorted by OpenCV, a straight line fitted per side in
// normalised coordinates, adjacent lines intersected and projected back.
std::array<cv::Point2d, 4> refine_corners(const cv::Mat& image, const vision::CameraModel& camera,
                                          const std::array<cv::Point2d, 4>& rough) {
  const cv::Matx33d K(camera.fx_px, 0, camera.cx_px, 0, camera.fy_px, camera.cy_px, 0, 0, 1);
  const std::vector<double> dist(camera.distortion.begin(), camera.distortion.end());
  std::array<cv::Vec3d, 4> lines;  // homogeneous lines in normalised coordinates
  for (int k = 0; k < 4; ++k) {
    const cv::Point2d p0 = rough[k], p1 = rough[(k + 1) % 4];
    const cv::Point2d along = (p1 - p0) / cv::norm(p1 - p0), normal(-along.y, along.x);
    const double reach = 4.0, step = 0.125;
    std::vector<cv::Point2d> edge;
    for (double t = 0.15; t <= 0.85; t += 0.02) {
      const cv::Point2d q = p0 + t * (p1 - p0);
      const double first = bilinear(image, q - reach * normal), last = bilinear(image, q + reach * normal);
      double integral = 0;
      for (double o = -reach; o < reach - 1e-9; o += step) {
        const double f0 = (bilinear(image, q + o * normal) - first) / (last - first);
        const double f1 = (bilinear(image, q + (o + step) * normal) - first) / (last - first);
        integral += 0.5 * (f0 + f1) * step;
      }
      edge.push_back(q + (reach - integral) * normal);
    }
    std::vector<cv::Point2d> normalised;
    cv::undistortPoints(edge, normalised, K, dist, cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-14));
    cv::Vec4d fit;
    cv::fitLine(normalised, fit, cv::DIST_L2, 0, 1e-9, 1e-9);
    const cv::Vec3d a(fit[2], fit[3], 1), b(fit[2] + fit[0], fit[3] + fit[1], 1);
    lines[k] = a.cross(b);
  }
  std::array<cv::Point2d, 4> refined;
  for (int k = 0; k < 4; ++k) {
    const cv::Vec3d x = lines[(k + 3) % 4].cross(lines[k]);  // corner k joins sides k-1 and k
    std::vector<cv::Point3d> object{{x[0] / x[2], x[1] / x[2], 1.0}};
    std::vector<cv::Point2d> image_pt;
    cv::projectPoints(object, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, dist, image_pt);
    refined[k] = image_pt[0];
  }
  return refined;
}

struct CornerErrors {
  int tags_found = 0;
  double worst_refined_px = 0;  // refined corners against the projection
  double worst_raw_px = 0;      // libapriltag's corners against the projection
  cv::Point2d mean_raw_px;      // their mean offset: tests the half-pixel convention
};

CornerErrors corner_errors(const cv::Mat& image, const vision::CameraModel& camera,
                           const Eigen::Isometry3d& T_camera_fixture, const kinematics::Fixture& fixture) {
  CornerErrors e;
  const auto detections = detect(image);
  e.tags_found = static_cast<int>(detections.size());
  for (const auto& d : detections) {
    const kinematics::FixtureTag* tag = nullptr;
    for (const auto& t : fixture.tags)
      if (t.id == d.id) tag = &t;
    EXPECT_NE(tag, nullptr) << "detected an id not on the fixture: " << d.id;
    if (!tag) continue;
    const auto corners = tag->corners_fixture_mm();
    const auto refined = refine_corners(image, camera, d.corners);
    for (int k = 0; k < 4; ++k) {
      const cv::Point2d expected = project(camera, T_camera_fixture, corners[k]);
      e.worst_raw_px = std::max(e.worst_raw_px, cv::norm(d.corners[k] - expected));
      e.worst_refined_px = std::max(e.worst_refined_px, cv::norm(refined[k] - expected));
      e.mean_raw_px += (d.corners[k] - expected) / (4.0 * detections.size());
    }
  }
  return e;
}

cv::Point2d centroid_of_difference(const cv::Mat& on, const cv::Mat& off, const cv::Point2d& around, int half) {
  double sw = 0, su = 0, sv = 0;
  for (int v = static_cast<int>(around.y) - half; v <= static_cast<int>(around.y) + half; ++v)
    for (int u = static_cast<int>(around.x) - half; u <= static_cast<int>(around.x) + half; ++u) {
      const double w = static_cast<double>(on.at<std::uint8_t>(v, u)) - off.at<std::uint8_t>(v, u);
      sw += w;
      su += w * u;
      sv += w * v;
    }
  return {su / sw, sv / sw};
}

}  // namespace

TEST(CameraRenderer, TagsDetectedUprightWithCornersAtTheirProjection) {
  const auto camera = test::wrist_camera();
  const auto fixture = test::dual_psd_fixture();
  const CameraRenderer renderer(camera);
  for (const auto& [yaw, tilt] : {std::pair{0.0, 0.0}, std::pair{0.5, 0.15}, std::pair{-2.3, -0.25}}) {
    const Eigen::Isometry3d T_camera_fixture = test::camera_above_fixture(330, yaw, tilt);
    const cv::Mat image = renderer.render(T_camera_fixture, fixture, {}, RenderOptions::ideal(), 1);
    const CornerErrors e = corner_errors(image, camera, T_camera_fixture, fixture);
    EXPECT_EQ(e.tags_found, 4) << "yaw " << yaw;
    // Right id and corner order: a tag drawn rotated would be off by its whole side (~80 px).
    EXPECT_LT(e.worst_raw_px, 0.5) << "yaw " << yaw;
    EXPECT_LT(cv::norm(e.mean_raw_px), 0.15) << "yaw " << yaw;  // a half-pixel slip would show 0.7
    EXPECT_LT(e.worst_refined_px, 0.1) << "yaw " << yaw;
  }
}

TEST(CameraRenderer, CornersStayUnbiasedWithDefaultBlurNoiseAndLighting) {
  const auto camera = test::wrist_camera();
  const auto fixture = test::dual_psd_fixture();
  const Eigen::Isometry3d T_camera_fixture = test::camera_above_fixture(300, 1.1, 0.2);
  const cv::Mat image = sim::render_camera_image(camera, T_camera_fixture, fixture, {}, RenderOptions{}, 3);
  const CornerErrors e = corner_errors(image, camera, T_camera_fixture, fixture);
  EXPECT_EQ(e.tags_found, 4);
  EXPECT_LT(e.worst_raw_px, 0.5);
  EXPECT_LT(e.worst_refined_px, 0.1);
}

TEST(CameraRenderer, SpotCentroidAtProjectionOfItsPoint) {
  const auto camera = test::wrist_camera();
  const auto fixture = test::dual_psd_fixture();
  const Eigen::Isometry3d T_camera_fixture = test::camera_above_fixture(250, 0.7, 0.1, Eigen::Vector2d(-20, 5));
  const CameraRenderer renderer(camera);
  // One spot on the white plate, one on PSD1's tilted window, 1.3 mm off its centre.
  const Eigen::Vector3d on_plate(13.7, 31.2, 0.0);
  const Eigen::Vector3d on_psd = fixture.psds[0].T_fixture_psd * Eigen::Vector3d(1.3, -0.8, 0);
  const RenderOptions options = RenderOptions::ideal();
  const cv::Mat off = renderer.render(T_camera_fixture, fixture, {}, options, 9);
  for (const Eigen::Vector3d& p : {on_plate, on_psd}) {
    const cv::Mat on = renderer.render(T_camera_fixture, fixture, {LaserSpot{p, 0.5}}, options, 9);
    const cv::Point2d expected = project(camera, T_camera_fixture, p);
    const cv::Point2d centroid = centroid_of_difference(on, off, expected, 12);
    EXPECT_LT(cv::norm(centroid - expected), 0.2) << "spot at " << p.transpose();
    // Laser off is the same scene: the images differ only around the spot.
    cv::Mat diff;
    cv::absdiff(on, off, diff);
    cv::Mat mask = cv::Mat::ones(on.size(), CV_8U);
    cv::circle(mask, cv::Point(static_cast<int>(expected.x), static_cast<int>(expected.y)), 15, 0, -1);
    EXPECT_EQ(cv::countNonZero(diff.mul(mask)), 0);
  }
}

TEST(CameraRenderer, PsdWindowsDarkOnWhitePlate) {
  const auto camera = test::wrist_camera();
  const auto fixture = test::dual_psd_fixture();
  const Eigen::Isometry3d T_camera_fixture = test::camera_above_fixture(300, 0.0, 0.0, Eigen::Vector2d(0, 0));
  const cv::Mat image = sim::render_camera_image(camera, T_camera_fixture, fixture, {}, RenderOptions::ideal(), 0);
  for (const auto& psd : fixture.psds) {
    const cv::Point2d c = project(camera, T_camera_fixture, psd.T_fixture_psd.translation());
    EXPECT_LT(image.at<std::uint8_t>(cv::Point(c)), 40) << psd.id;
  }
  const cv::Point2d plate = project(camera, T_camera_fixture, Eigen::Vector3d(0, 30, 0));
  EXPECT_GT(image.at<std::uint8_t>(cv::Point(plate)), 180);
}

TEST(CameraRenderer, SameSeedSameImage) {
  const auto camera = test::wrist_camera();
  const auto fixture = test::dual_psd_fixture();
  const Eigen::Isometry3d T = test::camera_above_fixture(300, 0.3, 0.1);
  const CameraRenderer renderer(camera);
  const std::vector<LaserSpot> spot{{Eigen::Vector3d(5, 20, 0), 1.0}};
  const cv::Mat a = renderer.render(T, fixture, spot, RenderOptions{}, 42);
  const cv::Mat b = renderer.render(T, fixture, spot, RenderOptions{}, 42);
  const cv::Mat c = renderer.render(T, fixture, spot, RenderOptions{}, 43);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_INF), 0.0);
}

TEST(CameraRenderer, RefusesWhatItCannotDraw) {
  auto fixture = test::dual_psd_fixture();
  const auto camera = test::wrist_camera();
  const Eigen::Isometry3d T = test::camera_above_fixture(300, 0, 0);
  fixture.tags[0].id = 100000;
  EXPECT_THROW(sim::render_camera_image(camera, T, fixture, {}, RenderOptions{}, 0), std::invalid_argument);
  fixture = test::dual_psd_fixture();
  fixture.tags[0].family = "tag16h5";
  EXPECT_THROW(sim::render_camera_image(camera, T, fixture, {}, RenderOptions{}, 0), std::invalid_argument);
  vision::CameraModel bad = camera;
  bad.fx_px = 0;
  EXPECT_THROW(CameraRenderer{bad}, std::invalid_argument);
}
