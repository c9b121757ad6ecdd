// The simulator's colour frames (sim::RenderOptions::colour, lamps, glints;
// data/scenarios/README.md "Colour frames"): the camera response to a
// wavelength against its closed form, the plate's colour measured in the
// frame, grey frames untouched by the new keys, and the vision colour path
// against the simulator's ground truth (the true spot's projection, the true
// pose) with lamps and glints in view.
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "pointcal/datasets/section_files.hpp"
#include "pointcal/sim/camera_renderer.hpp"
#include "pointcal/vision/camera_geometry.hpp"
#include "pointcal/vision/fixture_pose.hpp"
#include "pointcal/vision/laser_spot.hpp"
#include "pointcal/vision/tag_detector.hpp"
#include "vision_test_scenes.hpp"

namespace {

using namespace pointcal;

TEST(LaserSensorRgb, MatchesTheFilterCurves) {
  // R, G, B = 0.02 + exp(-((nm - c) / s)^2 / 2), c = 600, 535, 455, s = 40, 40, 30, over the largest.
  auto curve = [](double nm, double c, double s) { return 0.02 + std::exp(-0.5 * std::pow((nm - c) / s, 2)); };
  for (double nm : {650.0, 532.0, 450.0, 405.0}) {
    const Eigen::Vector3d raw(curve(nm, 600, 40), curve(nm, 535, 40), curve(nm, 455, 30));
    EXPECT_LT((sim::laser_sensor_rgb(nm) - raw / raw.maxCoeff()).norm(), 1e-15) << nm;
  }
  EXPECT_LT((sim::laser_sensor_rgb(650.0) - sim::ColourOptions{}.laser_rgb).cwiseAbs().maxCoeff(), 5e-4)
      << "the default is 650 nm to 3 digits";
  EXPECT_EQ(vision::laser_channel(532.0), vision::LaserChannel::green);
  EXPECT_GT(sim::laser_sensor_rgb(532.0).y(), 0.99);
  EXPECT_THROW(sim::laser_sensor_rgb(-1.0), std::invalid_argument);
}

class SimColourFrames : public ::testing::Test {
 protected:
  void SetUp() override {
    fixture_ = datasets::load_fixture_file(POINTCAL_SOURCE_DIR "/data/fixtures/dual-psd.yaml");
    colour_.colour = sim::ColourOptions{};
    colour_.colour->plate_rgb = Eigen::Vector3d(0.5, 0.5, 0.6);
    colour_.colour->laser_rgb = sim::laser_sensor_rgb(650.0);
    colour_.spot_peak_grey = 500.0;  // clips red; the core turns white
    colour_.lamps = {{{80, 70}, 16, 900, 60}, {{1200, 950}, 9, 700, 60}};
    colour_.glints = {{{260, 900}, 1.5, 350}, {{1020, 120}, 2.0, 300}};
  }
  kinematics::Fixture fixture_;
  sim::CameraRenderer renderer_{test::test_camera()};
  sim::RenderOptions colour_;
};

TEST_F(SimColourFrames, GreyStaysGreyAndColourIsBgrWithThePlateColour) {
  const Eigen::Isometry3d T = test::looking_down(300.0, 0.25, 0.4);
  sim::RenderOptions grey;
  EXPECT_EQ(renderer_.render(T, fixture_, {}, grey, 1).type(), CV_8UC1);
  const cv::Mat frame = renderer_.render(T, fixture_, {}, colour_, 1);
  ASSERT_EQ(frame.type(), CV_8UC3);
  // A patch of bare plate (between the tags, clear of the PSDs): B / R = 0.6 / 0.5.
  const auto centre = vision::project_fixture_point(renderer_.camera(), T, Eigen::Vector3d(0.0, -45.0, 0.0));
  ASSERT_TRUE(centre);
  const cv::Scalar mean = cv::mean(frame(cv::Rect(int(centre->x()) - 4, int(centre->y()) - 4, 9, 9)));
  EXPECT_NEAR(mean[0] / mean[2], 0.6 / 0.5, 0.02) << mean;
  EXPECT_NEAR(mean[1] / mean[2], 1.0, 0.02) << mean;
}

TEST_F(SimColourFrames, VisionFindsTheTrueSpotAndPoseWithLampsAndGlints) {
  vision::TagDetector detector(fixture_);
  const Eigen::Vector3d spots[] = {{10.3, 30.7, 0}, {-60.2, 12.4, 0}, {55.5, -31.1, 0}};
  const Eigen::Isometry3d views[] = {test::looking_down(300.0, 0.25, 0.4), test::looking_down(290.0, -0.3, 2.5),
                                     test::looking_down(310.0, 0.1, -1.2)};
  for (int i = 0; i < 3; ++i) {
    const cv::Mat on = renderer_.render(views[i], fixture_, {{spots[i], 1.0}}, colour_, 10 + i);
    const cv::Mat off = renderer_.render(views[i], fixture_, {}, colour_, 20 + i);
    const Eigen::Vector2d truth = *vision::project_fixture_point(renderer_.camera(), views[i], spots[i]);
    const auto tags = detector.detect(on);
    ASSERT_EQ(tags.size(), fixture_.tags.size()) << "view " << i;
    const auto pose = vision::estimate_fixture_pose(renderer_.camera(), fixture_, tags);
    ASSERT_EQ(pose.status, vision::PoseStatus::ok);
    EXPECT_LE((pose.T_camera_fixture.translation() - views[i].translation()).norm(), 0.5);
    const auto single = vision::locate_laser_spot_single(on, tags);
    const auto pair = vision::locate_laser_spot(on, off);
    ASSERT_TRUE(single.spot) << single.reason;
    ASSERT_TRUE(pair.spot) << pair.reason;
    EXPECT_GT(single.spot->saturated_px, 0) << "the spot over-exposes";
    EXPECT_LT((single.spot->pixel_px - truth).norm(), 0.1) << "view " << i;
    EXPECT_LT((pair.spot->pixel_px - truth).norm(), 0.1) << "view " << i;
    EXPECT_FALSE(vision::locate_laser_spot_single(off, detector.detect(off)).spot) << "lamps and glints are not spots";
    EXPECT_FALSE(vision::locate_laser_spot(off, renderer_.render(views[i], fixture_, {}, colour_, 30 + i)).spot);
    // The grey path on the same frame's grey would see the lamps and glints.
    cv::Mat grey;
    cv::cvtColor(on, grey, cv::COLOR_BGR2GRAY);
    const auto grey_single = vision::locate_laser_spot_single(grey, tags);
    std::cout << "view " << i << ": colour single " << (single.spot->pixel_px - truth).norm() << " px, pair "
              << (pair.spot->pixel_px - truth).norm() << " px; grey single on the same frame: "
              << (grey_single.spot ? "a spot" : grey_single.reason) << "\n";
  }
}

}  // namespace
