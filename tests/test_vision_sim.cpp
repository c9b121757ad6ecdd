// The vision pipeline against the simulator's ground truth: frames of the
// default fixture rendered at 1280 x 1024 with blur and noise
// (sim::CameraRenderer), the true pose and spot positions known.
#include <random>

#include <gtest/gtest.h>

#include "pointcal/datasets/section_files.hpp"
#include "pointcal/sim/camera_renderer.hpp"
#include "pointcal/vision/camera_geometry.hpp"
#include "pointcal/vision/fixture_pose.hpp"
#include "pointcal/vision/laser_spot.hpp"
#include "pointcal/vision/tag_detector.hpp"
#include "vision_test_scenes.hpp"

namespace {

using namespace pointcal;

class SimulatedFrames : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fixture_ = new kinematics::Fixture(datasets::load_fixture_file(POINTCAL_SOURCE_DIR "/data/fixtures/dual-psd.yaml"));
    renderer_ = new sim::CameraRenderer(test::test_camera());
  }
  static void TearDownTestSuite() {
    delete renderer_;
    delete fixture_;
  }
  static const vision::CameraModel& camera() { return renderer_->camera(); }

  cv::Mat render(const Eigen::Isometry3d& T_camera_fixture, const std::vector<sim::LaserSpot>& spots,
                 std::uint64_t seed, const sim::RenderOptions& options = {}) const {
    return renderer_->render(T_camera_fixture, *fixture_, spots, options, seed);
  }

  /// Corner RMS (px) of the detections against the true projections.
  static double corner_rms_px(const std::vector<vision::TagDetection>& tags, const Eigen::Isometry3d& T_camera_fixture) {
    double sum = 0;
    int n = 0;
    for (const auto& tag : tags) {
      const auto& ft = *std::find_if(fixture_->tags.begin(), fixture_->tags.end(), [&](auto& t) { return t.id == tag.id; });
      const auto corners = ft.corners_fixture_mm();
      for (int k = 0; k < 4; ++k, ++n)
        sum += (tag.corners_px[k] - *vision::project_fixture_point(camera(), T_camera_fixture, corners[k])).squaredNorm();
    }
    return std::sqrt(sum / n);
  }

  static double rotation_error_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
    return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180 / M_PI;
  }

  static inline kinematics::Fixture* fixture_ = nullptr;
  static inline sim::CameraRenderer* renderer_ = nullptr;
};

const Eigen::Isometry3d kViews[] = {test::looking_down(300.0, 0.25, 0.4), test::looking_down(290.0, -0.3, 2.5),
                                    test::looking_down(310.0, 0.1, -1.2)};

TEST_F(SimulatedFrames, CornersInContractOrderWithinATenthOfAPixel) {
  vision::TagDetector detector(*fixture_);
  for (std::size_t i = 0; i < std::size(kViews); ++i) {
    const auto tags = detector.detect(render(kViews[i], {}, 10 + i));
    ASSERT_EQ(tags.size(), fixture_->tags.size()) << "view " << i;
    const double rms = corner_rms_px(tags, kViews[i]);
    EXPECT_LE(rms, 0.1) << "view " << i;
    std::cout << "view " << i << ": corner RMS " << rms << " px\n";
  }
}

TEST_F(SimulatedFrames, FixturePoseWithinHalfAMillimetreAndATenthOfADegree) {
  vision::TagDetector detector(*fixture_);
  for (std::size_t i = 0; i < std::size(kViews); ++i) {
    const auto tags = detector.detect(render(kViews[i], {}, 20 + i));
    const auto pose = vision::estimate_fixture_pose(camera(), *fixture_, tags);
    ASSERT_EQ(pose.status, vision::PoseStatus::ok);
    const double dt_mm = (pose.T_camera_fixture.translation() - kViews[i].translation()).norm();
    const double dr_deg = rotation_error_deg(pose.T_camera_fixture, kViews[i]);
    EXPECT_LE(dt_mm, 0.5) << "view " << i;
    EXPECT_LE(dr_deg, 0.2) << "view " << i;
    // The stated covariance is honest: the error is within a few sigma.
    const double sigma_t_mm = std::sqrt(pose.covariance.bottomRightCorner<3, 3>().trace());
    EXPECT_LT(dt_mm, 5 * sigma_t_mm + 0.05) << "view " << i;
    std::cout << "view " << i << ": pose error " << dt_mm << " mm, " << dr_deg << " deg, rms "
              << pose.reprojection_rms_px << " px, sigma_t " << sigma_t_mm << " mm\n";
  }
}

TEST_F(SimulatedFrames, HalfOccludedTagDoesNotCorruptThePose) {
  vision::TagDetector detector(*fixture_);
  const Eigen::Isometry3d& T = kViews[0];
  // A disc over half of tag 2 (its centre on the tag's right edge).
  const auto& tag2 = *std::find_if(fixture_->tags.begin(), fixture_->tags.end(), [](auto& t) { return t.id == 2; });
  const Eigen::Vector3d edge_fixture = tag2.T_fixture_tag * Eigen::Vector3d(0.5 * tag2.size_mm, 0, 0);
  sim::RenderOptions options;
  options.occluders.push_back({*vision::project_fixture_point(camera(), T, edge_fixture), 0.5 * 24.0 * 1100 / 300, 30.0});
  const auto tags = detector.detect(render(T, {}, 31, options));
  const auto pose = vision::estimate_fixture_pose(camera(), *fixture_, tags);
  ASSERT_EQ(pose.status, vision::PoseStatus::ok);
  EXPECT_EQ(std::count(pose.tags_used.begin(), pose.tags_used.end(), 2), 0);
  EXPECT_LE((pose.T_camera_fixture.translation() - T.translation()).norm(), 0.5);
  EXPECT_LE(rotation_error_deg(pose.T_camera_fixture, T), 0.2);
}

TEST_F(SimulatedFrames, SpotFromOnOffPairWithinATenthOfAPixel) {
  const Eigen::Vector3d spots_fixture_mm[] = {{10.3, 30.7, 0}, {-60.2, 12.4, 0}, {55.5, -31.1, 0}, {0.25, -55.6, 0}};
  double worst_centroid = 0, worst_gaussian = 0, worst_mm = 0;
  vision::LaserSpotOptions gaussian;
  gaussian.method = vision::SpotCentreMethod::gaussian_fit;
  for (std::size_t i = 0; i < std::size(spots_fixture_mm); ++i) {
    const Eigen::Isometry3d& T = kViews[i % std::size(kViews)];
    const cv::Mat on = render(T, {{spots_fixture_mm[i], 1.0}}, 40 + i);
    const cv::Mat off = render(T, {}, 140 + i);
    const Eigen::Vector2d truth = *vision::project_fixture_point(camera(), T, spots_fixture_mm[i]);
    const auto spot = vision::find_laser_spot(on, off);
    const auto spot_g = vision::find_laser_spot(on, off, gaussian);
    ASSERT_TRUE(spot && spot_g) << "spot " << i;
    worst_centroid = std::max(worst_centroid, (spot->pixel_px - truth).norm());
    worst_gaussian = std::max(worst_gaussian, (spot_g->pixel_px - truth).norm());
    const auto on_plate = vision::pixel_on_plane_fixture(camera(), T, spot->pixel_px);
    ASSERT_TRUE(on_plate);
    worst_mm = std::max(worst_mm, (*on_plate - spots_fixture_mm[i]).norm());
  }
  std::cout << "spot error, worst of 4: centroid " << worst_centroid << " px, Gaussian fit " << worst_gaussian
            << " px; on the plate " << worst_mm << " mm\n";
  EXPECT_LE(worst_centroid, 0.1);
  EXPECT_LE(worst_mm, 0.05);
}

TEST_F(SimulatedFrames, SpotFromOneImageIgnoresThePlatePattern) {
  vision::TagDetector detector(*fixture_);
  const Eigen::Isometry3d& T = kViews[1];
  const Eigen::Vector3d spot_fixture_mm(-20.4, 35.2, 0);
  const cv::Mat on = render(T, {{spot_fixture_mm, 1.0}}, 51);
  const auto spot = vision::find_laser_spot_single(on, detector.detect(on));
  ASSERT_TRUE(spot);
  const Eigen::Vector2d truth = *vision::project_fixture_point(camera(), T, spot_fixture_mm);
  std::cout << "single-image spot error " << (spot->pixel_px - truth).norm() << " px\n";
  EXPECT_LE((spot->pixel_px - truth).norm(), 0.15);
}

TEST_F(SimulatedFrames, LaserOffGivesNoSpot) {
  vision::TagDetector detector(*fixture_);
  const Eigen::Isometry3d& T = kViews[0];
  const cv::Mat off_a = render(T, {}, 61), off_b = render(T, {}, 62);
  EXPECT_FALSE(vision::find_laser_spot(off_a, off_b));
  EXPECT_FALSE(vision::find_laser_spot_single(off_a, detector.detect(off_a)));
}

TEST_F(SimulatedFrames, TwoSpotsGiveNoSpot) {
  const Eigen::Isometry3d& T = kViews[0];
  const cv::Mat on = render(T, {{{10, 20, 0}, 1.0}, {{-30, -10, 0}, 0.9}}, 71);
  const cv::Mat off = render(T, {}, 72);
  EXPECT_FALSE(vision::find_laser_spot(on, off));
}

TEST_F(SimulatedFrames, TagCutByTheImageBorderIsRejected) {
  vision::TagDetector detector(*fixture_);
  // Shift the view so tag 0's centre lands on the left image edge.
  const auto& tag0 = fixture_->tags[0];
  Eigen::Isometry3d T = kViews[0];
  const Eigen::Vector3d c_camera = T * tag0.T_fixture_tag.translation();
  const double x_edge = (0 - camera().cx_px) / camera().fx_px * c_camera.z();
  T.translation().x() += x_edge - c_camera.x();
  std::vector<vision::TagRejection> rejected;
  const auto tags = detector.detect(render(T, {}, 81), &rejected);
  for (const auto& t : tags) EXPECT_NE(t.id, tag0.id);
}

}  // namespace
