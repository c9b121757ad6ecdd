// The tag detector on a real photograph: ViSP's AprilTag.pgm (Debian's
// visp-images-data), 12 tag36h11 tags, against ViSP's reference corners and poses.
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "pointcal/kinematics/transform.hpp"
#include "pointcal/vision/fixture_pose.hpp"
#include "pointcal/vision/tag_detector.hpp"

namespace {

using namespace pointcal;

const std::string kVispDir = "/usr/share/visp-images-data/ViSP-images/AprilTag/";

/// ViSP's reference corners: "36h11_id:_N" then four lines "v u" (row, column)
/// in libapriltag's pixel convention; returned in OpenCV's (u, v) convention.
std::map<int, std::array<Eigen::Vector2d, 4>> read_reference_corners() {
  std::ifstream in(kVispDir + "ground_truth_detection.txt");
  std::map<int, std::array<Eigen::Vector2d, 4>> out;
  std::string label;
  while (in >> label) {
    const int id = std::stoi(label.substr(label.rfind('_') + 1));
    std::array<Eigen::Vector2d, 4> corners;
    for (auto& c : corners) {
      double row = 0, column = 0;
      in >> row >> column;
      c = Eigen::Vector2d(column - 0.5, row - 0.5);
    }
    out[id] = corners;
  }
  return out;
}

/// ViSP's reference tag poses: "36h11_id:_N tx ty tz tux tuy tuz" (m, theta-u)
/// in ViSP's tag frame, which is the contract's (x right, y up, z out of the face).
std::map<int, Eigen::Isometry3d> read_reference_poses() {
  std::ifstream in(kVispDir + "ground_truth_pose.txt");
  std::map<int, Eigen::Isometry3d> out;
  std::string label;
  while (in >> label) {
    const int id = std::stoi(label.substr(label.rfind('_') + 1));
    Eigen::Vector3d t, tu;
    in >> t.x() >> t.y() >> t.z() >> tu.x() >> tu.y() >> tu.z();
    out[id] = kinematics::make_isometry(1000.0 * t, Eigen::Quaterniond(kinematics::rotation_from_vector(tu)));
  }
  return out;
}

class VispPhotograph : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(kVispDir + "AprilTag.pgm"))
      GTEST_SKIP() << "visp-images-data is not installed (scripts/install-deps.sh)";
    image = cv::imread(kVispDir + "AprilTag.pgm", cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(image.empty());
  }
  cv::Mat image;
};

// ViSP's reference corners are libapriltag's own at full resolution, so they
// check the wrapper (ids, corner order, the 0.5 px convention) on that path:
// quad_decimate 1 and libapriltag's corners. The default detector refines the
// corners itself (refine_tag_corners; 0.045 px from the simulator's truth
// where libapriltag's are 0.080 px) and differs from this reference by about
// 0.1 px RMS; it is checked on this photograph by the poses below.
TEST_F(VispPhotograph, FindsAllTwelveTagsWithReferenceCorners) {
  const auto reference = read_reference_corners();
  ASSERT_EQ(reference.size(), 12u);
  std::vector<int> ids;
  for (int id = 8; id <= 19; ++id) ids.push_back(id);
  vision::TagDetectorOptions libapriltag_corners;
  libapriltag_corners.quad_decimate = 1.0f;
  libapriltag_corners.refine_corners = false;
  vision::TagDetector detector(ids, libapriltag_corners);
  const auto tags = detector.detect(image);
  ASSERT_EQ(tags.size(), 12u);
  double worst_px = 0;
  for (const auto& tag : tags) {
    ASSERT_TRUE(reference.count(tag.id)) << tag.id;
    for (int k = 0; k < 4; ++k) worst_px = std::max(worst_px, (tag.corners_px[k] - reference.at(tag.id)[k]).norm());
    EXPECT_GT(tag.decision_margin, detector.options().min_decision_margin);
  }
  EXPECT_LT(worst_px, 0.1);
  RecordProperty("worst_corner_error_px", std::to_string(worst_px));
}

TEST_F(VispPhotograph, DefaultDetectorFindsTheSameTwelveTags) {
  const auto reference = read_reference_corners();
  std::vector<int> ids;
  for (int id = 8; id <= 19; ++id) ids.push_back(id);
  vision::TagDetector detector(ids);
  const auto tags = detector.detect(image);
  ASSERT_EQ(tags.size(), 12u);
  for (const auto& tag : tags) {
    ASSERT_TRUE(reference.count(tag.id)) << tag.id;
    // The same tag, the same corner order: each corner nearest its reference.
    for (int k = 0; k < 4; ++k)
      for (int j = 0; j < 4; ++j)
        if (j != k) {
          EXPECT_LT((tag.corners_px[k] - reference.at(tag.id)[k]).norm(),
                    (tag.corners_px[k] - reference.at(tag.id)[j]).norm())
              << tag.id;
        }
  }
}

TEST_F(VispPhotograph, OnlyDeclaredIdsAreReturned) {
  vision::TagDetector detector(std::vector<int>{9, 13, 42});
  std::vector<vision::TagRejection> rejected;
  const auto tags = detector.detect(image, &rejected);
  ASSERT_EQ(tags.size(), 2u);
  EXPECT_EQ(tags[0].id, 9);
  EXPECT_EQ(tags[1].id, 13);
  EXPECT_EQ(rejected.size(), 10u);
}

TEST_F(VispPhotograph, CroppedTagTouchingTheBorderIsRejected) {
  // Tag 17's corners reach column ~21 (reference); crop the left 40 columns
  // away so the tag is cut by the new border.
  const cv::Mat cropped = image.colRange(40, image.cols).clone();
  vision::TagDetector detector(std::vector<int>{17});
  const auto tags = detector.detect(cropped);
  EXPECT_TRUE(tags.empty());
}

TEST_F(VispPhotograph, SingleTagPoseMatchesVispAndReportsAmbiguity) {
  // ViSP's camera for this photograph (its testAprilTag.cpp), no distortion, 53 mm tags.
  vision::CameraModel camera;
  camera.width_px = image.cols;
  camera.height_px = image.rows;
  camera.fx_px = 615.1674805;
  camera.fy_px = 615.1675415;
    // ViSP fed libapriltag's raw corners (+0.5) to this principal point, so the
  // same geometry in OpenCV's convention has it 0.5 px lower.
  camera.cx_px = 312.1889954 - 0.5;
  camera.cy_px = 243.4373779 - 0.5;
  const auto reference = read_reference_poses();
  std::vector<int> ids;
  for (int id = 8; id <= 19; ++id) ids.push_back(id);
  vision::TagDetector detector(ids);
  const auto tags = detector.detect(image);
  int compared = 0;
  for (const auto& tag : tags) {
    if (!reference.count(tag.id)) continue;
    kinematics::Fixture fixture;
    kinematics::FixtureTag ft;
    ft.id = tag.id;
    ft.size_mm = 53.0;
    fixture.tags = {ft};
    const auto pose = vision::estimate_fixture_pose(camera, fixture, {tag});
    EXPECT_EQ(pose.status, vision::PoseStatus::ambiguous);
    ASSERT_TRUE(pose.T_camera_fixture_alternative.has_value());
    const Eigen::Isometry3d T_expected = reference.at(tag.id);
    // One of the two planar solutions is ViSP's (ViSP's tolerance is 5 mm / 5e-3).
    double best_mm = 1e9, best_rad = 1e9;
    for (const auto& T : {pose.T_camera_fixture, *pose.T_camera_fixture_alternative}) {
      const double d_mm = (T.translation() - T_expected.translation()).norm();
      const double d_rad = Eigen::AngleAxisd(T.linear().transpose() * T_expected.linear()).angle();
      if (d_rad < best_rad) best_mm = d_mm, best_rad = d_rad;
    }
    EXPECT_LT(best_mm, 1.0) << tag.id;
    EXPECT_LT(best_rad, 0.005) << tag.id;
    ++compared;
  }
  EXPECT_EQ(compared, 12);
}

}  // namespace
