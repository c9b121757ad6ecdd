// The vision path on colour frames that pointcal's renderer did not make
// (colour_test_frames.hpp, an independent renderer whose truth is exact):
// four plate colours, lamps and glints in view, 1280 x 1024, gradient, blur,
// blooming and noise. Goals (issue 17): the spot on every laser-on frame
// within 0.1 px of the truth, single frame and on/off pair; no spot on any
// laser-off frame; tag corners and fixture pose as accurate as the grey
// frames of test_vision_sim (corner RMS <= 0.1 px, pose <= 0.5 mm, 0.2 deg).
#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "colour_test_frames.hpp"
#include "pointcal/vision/fixture_pose.hpp"
#include "pointcal/vision/laser_spot.hpp"
#include "pointcal/vision/tag_detector.hpp"
#include "vision_test_scenes.hpp"

namespace {

using namespace pointcal;
using test::colour::FrameSpec;
using test::colour::Rgb;

struct PlateColour {
  const char* name;
  Rgb albedo;
};
const PlateColour kPlates[] = {{"white", Rgb(0.88, 0.88, 0.86)},
                               {"mid-grey", Rgb(0.45, 0.45, 0.45)},
                               {"dark anodised", Rgb(0.07, 0.07, 0.09)},
                               {"blue anodised", Rgb(0.10, 0.20, 0.45)}};

const Eigen::Isometry3d kViews[] = {test::looking_down(300.0, 0.25, 0.4), test::looking_down(290.0, -0.3, 2.5),
                                    test::looking_down(310.0, 0.1, -1.2), test::looking_down(320.0, -0.15, 0.9)};
constexpr int kFramesPerPlate = 16;

class ColourFrames : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    renderer_ = new test::colour::ColourFrameRenderer(test::test_camera(false), test::four_tag_fixture());
  }
  static void TearDownTestSuite() { delete renderer_; }
  static const test::colour::ColourFrameRenderer& renderer() { return *renderer_; }

  /// A frame of plate `plate`: one spot on the plate away from the labels
  /// and edges, two lamps and three glints anywhere at least 30 px from it.
  static FrameSpec frame(int plate, int index) {
    std::mt19937_64 rng(1000 * plate + index);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    FrameSpec s;
    s.T_camera_fixture = kViews[index % 4];
    s.plate_albedo = kPlates[plate].albedo;
    s.seed = rng();
    const auto [lo, hi] = renderer().plate(s.plate_margin_mm);
    const kinematics::Fixture fixture = test::four_tag_fixture();
    for (;;) {
      const Eigen::Vector3d q(lo.x() + 10 + (hi.x() - lo.x() - 20) * unit(rng), lo.y() + 10 + (hi.y() - lo.y() - 20) * unit(rng), 0);
      bool near_label = false;
      for (const auto& tag : fixture.tags)
        near_label |= (tag.T_fixture_tag.inverse() * q).head<2>().cwiseAbs().maxCoeff() < 15.0 + 6.0;
      const Eigen::Vector2d px = renderer().project(s.T_camera_fixture, q);
      if (near_label || px.x() < 40 || px.y() < 40 || px.x() > 1240 || px.y() > 984) continue;
      s.spots.push_back({px, 1.2 + 1.8 * unit(rng), 150.0 * std::pow(20.0, unit(rng))});
      break;
    }
    const Eigen::Vector2d spot = s.spots[0].centre_px;
    // Lights keep off the spot and the tag labels (a lamp in front of a tag
    // hides it; that is another test's business).
    std::vector<Eigen::Vector2d> tag_centres;
    for (const auto& tag : fixture.tags) tag_centres.push_back(renderer().project(s.T_camera_fixture, tag.T_fixture_tag.translation()));
    auto away = [&](double clearance) {
      for (;;) {
        const Eigen::Vector2d p(20 + 1240 * unit(rng), 20 + 984 * unit(rng));
        bool clear = (p - spot).norm() > clearance;
        for (const auto& c : tag_centres) clear &= (p - c).norm() > 85 + clearance;
        if (clear) return p;
      }
    };
    for (int k = 0; k < 2; ++k) {
      test::colour::Lamp lamp;
      lamp.radius_px = 6 + 14 * unit(rng);
      lamp.level = 600 + 900 * unit(rng);
      lamp.centre_px = away(30 + 2 * lamp.radius_px);
      s.lamps.push_back(lamp);
    }
    for (int k = 0; k < 3; ++k) s.glints.push_back({away(30), 1.0 + 1.5 * unit(rng), 120 + 680 * unit(rng)});
    return s;
  }

  static FrameSpec laser_off(FrameSpec s) {
    s.spots.clear();
    s.seed ^= 0x5a5a5a5aULL;
    return s;
  }

  static double corner_rms_px(const std::vector<vision::TagDetection>& tags, const Eigen::Isometry3d& T) {
    const kinematics::Fixture fixture = test::four_tag_fixture();
    double sum = 0;
    int n = 0;
    for (const auto& tag : tags) {
      const auto corners = fixture.tags[static_cast<std::size_t>(tag.id)].corners_fixture_mm();
      for (int k = 0; k < 4; ++k, ++n) sum += (tag.corners_px[k] - renderer().project(T, corners[k])).squaredNorm();
    }
    return std::sqrt(sum / n);
  }

  static inline test::colour::ColourFrameRenderer* renderer_ = nullptr;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}
double worst(const std::vector<double>& v) { return v.empty() ? NAN : *std::max_element(v.begin(), v.end()); }

TEST_F(ColourFrames, SpotTagsAndPoseOnEveryPlateColour) {
  const kinematics::Fixture fixture = test::four_tag_fixture();
  const vision::CameraModel camera = test::test_camera(false);
  vision::TagDetector detector(fixture);
  for (int plate = 0; plate < static_cast<int>(std::size(kPlates)); ++plate) {
    std::vector<double> single_px, pair_px, corner_rms, pose_mm, pose_deg;
    int false_single = 0, false_pair = 0, missed = 0;
    for (int i = 0; i < kFramesPerPlate; ++i) {
      const FrameSpec on_spec = frame(plate, i);
      const cv::Mat on = renderer().render(on_spec), off = renderer().render(laser_off(on_spec));
      const Eigen::Vector2d truth = on_spec.spots[0].centre_px;
      const auto tags = detector.detect(on);
      const auto single = vision::locate_laser_spot_single(on, tags);
      const auto pair = vision::locate_laser_spot(on, off);
      if (single.spot) single_px.push_back((single.spot->pixel_px - truth).norm());
      if (pair.spot) pair_px.push_back((pair.spot->pixel_px - truth).norm());
      missed += !single.spot + !pair.spot;
      EXPECT_TRUE(single.spot) << kPlates[plate].name << " frame " << i << ": " << single.reason;
      EXPECT_TRUE(pair.spot) << kPlates[plate].name << " frame " << i << ": " << pair.reason;
      if (single.spot)
        EXPECT_LT((single.spot->pixel_px - truth).norm(), 0.1) << kPlates[plate].name << " frame " << i
                                                                << " sigma " << on_spec.spots[0].sigma_px
                                                                << " peak " << on_spec.spots[0].peak;
      if (pair.spot) EXPECT_LT((pair.spot->pixel_px - truth).norm(), 0.1) << kPlates[plate].name << " frame " << i;

      // Laser off: nothing, single or paired with another laser-off frame.
      FrameSpec off2_spec = laser_off(on_spec);
      off2_spec.seed += 17;
      const cv::Mat off2 = renderer().render(off2_spec);
      const auto none_single = vision::locate_laser_spot_single(off, detector.detect(off));
      const auto none_pair = vision::locate_laser_spot(off, off2);
      false_single += none_single.spot.has_value();
      false_pair += none_pair.spot.has_value();
      EXPECT_FALSE(none_single.spot) << kPlates[plate].name << " frame " << i;
      EXPECT_FALSE(none_single.reason.empty());
      EXPECT_FALSE(none_pair.spot) << kPlates[plate].name << " frame " << i;

      ASSERT_EQ(tags.size(), fixture.tags.size()) << kPlates[plate].name << " frame " << i;
      corner_rms.push_back(corner_rms_px(tags, on_spec.T_camera_fixture));
      const auto pose = vision::estimate_fixture_pose(camera, fixture, tags);
      ASSERT_EQ(pose.status, vision::PoseStatus::ok);
      pose_mm.push_back((pose.T_camera_fixture.translation() - on_spec.T_camera_fixture.translation()).norm());
      pose_deg.push_back(Eigen::AngleAxisd(pose.T_camera_fixture.linear().transpose() * on_spec.T_camera_fixture.linear())
                             .angle() * 180 / M_PI);
    }
    EXPECT_LE(worst(corner_rms), 0.1) << kPlates[plate].name;
    EXPECT_LE(worst(pose_mm), 0.5) << kPlates[plate].name;
    EXPECT_LE(worst(pose_deg), 0.2) << kPlates[plate].name;
    std::cout << kPlates[plate].name << ": spot error single median " << median(single_px) << " worst "
              << worst(single_px) << " px, pair median " << median(pair_px) << " worst " << worst(pair_px)
              << " px, missed " << missed << "/" << 2 * kFramesPerPlate << ", false spots off-frames single "
              << false_single << " pair " << false_pair << " /" << kFramesPerPlate << "; corner RMS median "
              << median(corner_rms) << " worst " << worst(corner_rms) << " px; pose worst " << worst(pose_mm)
              << " mm " << worst(pose_deg) << " deg\n";
  }
}

TEST_F(ColourFrames, ASecondSpotOfTheLaserColourIsAmbiguous) {
  for (int plate = 0; plate < static_cast<int>(std::size(kPlates)); ++plate) {
    FrameSpec s = frame(plate, 3);
    test::colour::Spot second = s.spots[0];
    // Toward the image centre, on the plate or beyond it: a red blob either way.
    second.centre_px += Eigen::Vector2d(second.centre_px.x() < 640 ? 60.0 : -60.0, second.centre_px.y() < 512 ? 35.0 : -35.0);
    second.peak *= 0.8;
    s.spots.push_back(second);
    const cv::Mat on = renderer().render(s), off = renderer().render(laser_off(s));
    const auto single = vision::locate_laser_spot_single(on, {});
    const auto pair = vision::locate_laser_spot(on, off);
    EXPECT_FALSE(single.spot) << kPlates[plate].name;
    EXPECT_NE(single.reason.find("ambiguous"), std::string::npos) << single.reason;
    EXPECT_FALSE(pair.spot) << kPlates[plate].name;
    EXPECT_NE(pair.reason.find("ambiguous"), std::string::npos) << pair.reason;
  }
}

TEST_F(ColourFrames, TheLaserColourDecides) {
  // A green laser (532 nm): found when the options say green, not taken for
  // a red one, and a red laser is not found by a detector told green.
  FrameSpec s = frame(1, 5);
  s.laser_response = Rgb(0.06, 1.0, 0.18);
  const cv::Mat green = renderer().render(s);
  vision::LaserSpotOptions green_options;
  green_options.laser_wavelength_nm = 532.0;
  const auto found = vision::locate_laser_spot_single(green, {}, green_options);
  ASSERT_TRUE(found.spot) << found.reason;
  EXPECT_LT((found.spot->pixel_px - s.spots[0].centre_px).norm(), 0.1);
  const auto as_red = vision::locate_laser_spot_single(green, {});
  EXPECT_FALSE(as_red.spot);
  EXPECT_NE(as_red.reason.find("red chroma"), std::string::npos) << as_red.reason;
  const cv::Mat red = renderer().render(frame(1, 5));
  EXPECT_FALSE(vision::locate_laser_spot_single(red, {}, green_options).spot);
}

// An over-exposed spot (peak 20000, sigma 2.5 px: every channel clips over
// a disc of several pixels, the white core, with blooming) on draw `index`
// of plate `plate` (frame(plate, index), its lamps and glints included),
// seen through a 128 x 128 window of the sensor around the spot: the same
// pinhole with its principal point shifted by the window's corner, so the
// renderer draws exactly that part of the full frame (the light gradient
// aside) at a hundredth of the cost. The truth is the renderer's own spot
// centre in the window.
TEST_F(ColourFrames, AnOverExposedWhiteCoreIsCentredFromItsRing) {
  // 100 draws per plate, single frame and on/off pair. Every centre returned
  // within kTolerancePx of the truth; a refusal (the core and the ring
  // disagree) is allowed but counted, and kept rare.
  constexpr int kDraws = 100;
  constexpr double kTolerancePx = 0.1;
  constexpr int kMaxRefusedPerPlate = 2;  // per path, of kDraws
  const kinematics::Fixture fixture = test::four_tag_fixture();
  for (int plate = 0; plate < static_cast<int>(std::size(kPlates)); ++plate) {
    std::vector<double> single_px, pair_px;
    int single_over = 0, pair_over = 0, single_refused = 0, pair_refused = 0;
    for (int i = 0; i < kDraws; ++i) {
      FrameSpec s = frame(plate, i);
      s.spots[0].peak = 20000.0;
      s.spots[0].sigma_px = 2.5;
      const cv::Point corner(static_cast<int>(std::lround(s.spots[0].centre_px.x())) - 64,
                             static_cast<int>(std::lround(s.spots[0].centre_px.y())) - 64);
      vision::CameraModel window = test::test_camera(false);
      window.width_px = window.height_px = 128;
      window.cx_px -= corner.x, window.cy_px -= corner.y;
      const Eigen::Vector2d shift(corner.x, corner.y);
      s.spots[0].centre_px -= shift;
      for (auto& lamp : s.lamps) lamp.centre_px -= shift;
      for (auto& glint : s.glints) glint.centre_px -= shift;
      const test::colour::ColourFrameRenderer r(window, fixture);
      const cv::Mat on = r.render(s), off = r.render(laser_off(s));
      const Eigen::Vector2d truth = s.spots[0].centre_px;
      cv::Mat planes[3];
      cv::split(on, planes);
      ASSERT_EQ(planes[0].at<std::uint8_t>(64, 64), 255) << kPlates[plate].name << " draw " << i << ": the core is white";
      ASSERT_EQ(planes[1].at<std::uint8_t>(64, 64), 255) << kPlates[plate].name << " draw " << i;
      const auto single = vision::locate_laser_spot_single(on, {});
      const auto pair = vision::locate_laser_spot(on, off);
      for (const auto* result : {&single, &pair}) {
        const bool is_single = result == &single;
        if (!result->spot) {
          ++(is_single ? single_refused : pair_refused);
          std::cout << kPlates[plate].name << " draw " << i << (is_single ? " single" : " pair")
                    << " refused: " << result->reason << "\n";
          EXPECT_NE(result->reason.find("over-exposed"), std::string::npos)
              << kPlates[plate].name << " draw " << i << ": " << result->reason;
          continue;
        }
        EXPECT_GT(result->spot->saturated_px, 20);
        const double error = (result->spot->pixel_px - truth).norm();
        (is_single ? single_px : pair_px).push_back(error);
        (is_single ? single_over : pair_over) += error > kTolerancePx;
        EXPECT_LT(error, kTolerancePx) << kPlates[plate].name << " draw " << i << (is_single ? " single" : " pair")
                                       << ": centre " << result->spot->pixel_px.transpose() << ", truth "
                                       << truth.transpose();
      }
    }
    EXPECT_LE(single_refused, kMaxRefusedPerPlate) << kPlates[plate].name;
    EXPECT_LE(pair_refused, kMaxRefusedPerPlate) << kPlates[plate].name;
    std::cout << kPlates[plate].name << ": over-exposed spot, " << kDraws << " draws; single worst " << worst(single_px)
              << " px, over " << kTolerancePx << " px " << single_over << ", refused " << single_refused
              << "; pair worst " << worst(pair_px) << " px, over " << pair_over << ", refused " << pair_refused << "\n";
  }
}

TEST_F(ColourFrames, ALopsidedOverExposedSpotIsRefusedNotCentred) {
  // An over-exposed spot with a second, weaker one merged into its side (a
  // reflection, a double beam): one blob, no centre to be had. The clipped
  // core and the ring disagree; the answer is a refusal that says so.
  for (int plate = 0; plate < static_cast<int>(std::size(kPlates)); ++plate) {
    FrameSpec s = frame(plate, 9);
    s.spots[0].peak = 20000.0;
    s.spots[0].sigma_px = 2.5;
    test::colour::Spot side = s.spots[0];
    side.centre_px.x() += 6.0;
    side.peak = 3000.0;
    s.spots.push_back(side);
    const cv::Mat on = renderer().render(s), off = renderer().render(laser_off(s));
    for (const auto& result : {vision::locate_laser_spot_single(on, {}), vision::locate_laser_spot(on, off)}) {
      std::cout << kPlates[plate].name << ": " << (result.spot ? "centre " : "refused: ") << result.reason;
      if (result.spot) std::cout << result.spot->pixel_px.transpose() << " main " << s.spots[0].centre_px.transpose();
      std::cout << "\n";
      EXPECT_FALSE(result.spot) << kPlates[plate].name;
      EXPECT_NE(result.reason.find("over-exposed spot: "), std::string::npos) << result.reason;
    }
  }
}

TEST_F(ColourFrames, ACoreOffTheCentreOfItsHaloIsRefusedOrKeptNearItsCore) {
  // A narrow over-exposed core inside a wide, unclipped halo whose centre
  // lies 1.5 px away (a beam with a side lobe, a dirty lens): the clipped
  // core and the ring around it do not share a centre. Both checks of the
  // ring must fire somewhere (its levels disagree; its centre is off the
  // core's), and what is not refused stays within their bound of the core
  // (1 px, and the 0.3 px the levels may scatter; where the plate's own light
  // clips with the halo, white, the clipped core is the halo's and so is
  // the centre: 1.5 px).
  int levels_disagree = 0, core_disagrees = 0, centred = 0;
  for (int plate = 0; plate < static_cast<int>(std::size(kPlates)); ++plate) {
    FrameSpec s = frame(plate, 9);
    s.spots[0].peak = 20000.0;
    s.spots[0].sigma_px = 1.5;
    test::colour::Spot halo = s.spots[0];
    halo.centre_px += Eigen::Vector2d(1.2, -0.9);
    halo.peak = 200.0;  // below clipping alone: the core is what clips
    halo.sigma_px = 5.0;
    s.spots.push_back(halo);
    const cv::Mat on = renderer().render(s), off = renderer().render(laser_off(s));
    for (const auto& result : {vision::locate_laser_spot_single(on, {}), vision::locate_laser_spot(on, off)}) {
      std::cout << kPlates[plate].name << ": " << (result.spot ? "centre, px from the core " : "refused: ")
                << (result.spot ? std::to_string((result.spot->pixel_px - s.spots[0].centre_px).norm()) : result.reason)
                << "\n";
      levels_disagree += result.reason.find("the levels of its ring disagree") != std::string::npos;
      core_disagrees += result.reason.find("its clipped core and its ring disagree") != std::string::npos;
      if (!result.spot) {
        EXPECT_EQ(result.reason.find("over-exposed spot: "), 0u) << result.reason;
        continue;
      }
      ++centred;
      EXPECT_LT((result.spot->pixel_px - s.spots[0].centre_px).norm(), plate == 0 ? 1.6 : 1.3) << kPlates[plate].name;
    }
  }
  EXPECT_GE(levels_disagree, 1);
  EXPECT_GE(core_disagrees, 1);
  EXPECT_LE(centred, 4);
}

TEST_F(ColourFrames, AClippedGlintBesideAnUnclippedSpotIsNotRefusedAsOverExposed) {
  // A neutral glint that clips every channel 4 px from a spot that clips
  // nowhere, inside the spot's centre window: the spot is found and centred
  // as an unclipped one, not refused as over-exposed because something else
  // clipped beside it. (The glint's light inside the centre window still
  // pulls the centre, by 0.27-0.36 px here: printed, not asserted; a limit
  // of its own.)
  int exercised = 0;
  for (int plate = 0; plate < static_cast<int>(std::size(kPlates)); ++plate) {
    FrameSpec s = frame(plate, 6);
    s.spots[0].peak = 120.0;
    s.spots[0].sigma_px = 1.6;
    s.glints.push_back({s.spots[0].centre_px + Eigen::Vector2d(4.5, 2.2), 1.2, 5000.0});
    const cv::Mat on = renderer().render(s), off = renderer().render(laser_off(s));
    const cv::Point centre(static_cast<int>(std::lround(s.spots[0].centre_px.x())),
                           static_cast<int>(std::lround(s.spots[0].centre_px.y())));
    if (on.at<cv::Vec3b>(centre)[2] == 255) {  // the red channel: on the white plate the spot clips on its own
      std::cout << kPlates[plate].name << ": the spot clips on its own here, not the case of this test\n";
      continue;
    }
    for (const auto& result : {vision::locate_laser_spot_single(on, {}), vision::locate_laser_spot(on, off)}) {
      EXPECT_NE(result.reason.rfind("over-exposed spot: ", 0), 0u) << kPlates[plate].name << ": " << result.reason;
      if (!result.spot) {  // too dim for this plate's chroma (blue): another refusal, not this test's case
        std::cout << kPlates[plate].name << ": " << result.reason << "\n";
        continue;
      }
      std::cout << kPlates[plate].name << ": " << result.spot->saturated_px << " clipped px in the window, centred "
                << (result.spot->pixel_px - s.spots[0].centre_px).norm() << " px from the truth\n";
      exercised += result.spot->saturated_px > 0;
    }
  }
  EXPECT_GE(exercised, 3);  // found with the glint's clipped pixels in its window, on three cases at least
}

TEST(LaserChannel, WavelengthsMapToTheChannelThatSeesThem) {
  EXPECT_EQ(vision::laser_channel(650.0), vision::LaserChannel::red);
  EXPECT_EQ(vision::laser_channel(635.0), vision::LaserChannel::red);
  EXPECT_EQ(vision::laser_channel(532.0), vision::LaserChannel::green);
  EXPECT_EQ(vision::laser_channel(450.0), vision::LaserChannel::blue);
  EXPECT_EQ(vision::laser_channel(405.0), vision::LaserChannel::blue);
  EXPECT_THROW(vision::laser_channel(std::nan("")), std::invalid_argument);
}

TEST(LaserSpotColour, MixedGreyAndColourPairIsMisuse) {
  const cv::Mat grey(64, 64, CV_8UC1, cv::Scalar(40)), colour(64, 64, CV_8UC3, cv::Scalar(40, 40, 40));
  EXPECT_THROW(vision::locate_laser_spot(colour, grey), std::invalid_argument);
  EXPECT_THROW(vision::locate_laser_spot(cv::Mat(64, 64, CV_16UC3), cv::Mat(64, 64, CV_16UC3)), std::invalid_argument);
}

}  // namespace
