// The tag detector on a colour (RGBA) file made elsewhere: ViSP's AprilTag
// benchmark render tag36_11_640x480.png (Debian's visp-images-data, GPL-2,
// Inria; the same package as test_vision_tag_detector_visp.cpp's photograph),
// five tag36h11 tags (ids 0-4) over a checkerboard, against ViSP's reference
// corners (corners_tag36_11.txt: "id" then four "u v" lines, libapriltag's
// own corners at full resolution, libapriltag's pixel convention, centres at
// +0.5). Not a photograph: Debian ships no photograph of AprilTags or of a
// laser spot beyond ViSP's AprilTag.pgm (docs/COLOUR.md).
#include <filesystem>
#include <fstream>
#include <map>

#include <gtest/gtest.h>

#include "pointcal/vision/image_file.hpp"
#include "pointcal/vision/tag_detector.hpp"

namespace {

using namespace pointcal;

const std::string kDir = "/usr/share/visp-images-data/ViSP-images/AprilTag/benchmark/640x480/";

std::map<int, std::array<Eigen::Vector2d, 4>> reference_corners() {
  std::ifstream in(kDir + "corners_tag36_11.txt");
  std::map<int, std::array<Eigen::Vector2d, 4>> out;
  int id = 0;
  while (in >> id)
    for (auto& c : out[id]) {
      in >> c.x() >> c.y();
      c -= Eigen::Vector2d(0.5, 0.5);  // to OpenCV's convention (pixel centres on integers)
    }
  return out;
}

TEST(VispBenchmarkColour, RgbaFileGivesTheReferenceCorners) {
  if (!std::filesystem::exists(kDir + "tag36_11_640x480.png"))
    GTEST_SKIP() << "visp-images-data is not installed (scripts/install-deps.sh)";
  const vision::ImageFile file = vision::read_image_file(kDir + "tag36_11_640x480.png", cv::IMREAD_UNCHANGED);
  ASSERT_TRUE(file.problem.empty()) << file.problem;
  ASSERT_EQ(file.image.channels(), 4) << "the file is RGBA";
  const auto reference = reference_corners();
  ASSERT_EQ(reference.size(), 5u);
  vision::TagDetectorOptions libapriltag_corners;
  libapriltag_corners.quad_decimate = 1.0f;
  libapriltag_corners.refine_corners = false;
  vision::TagDetector raw({0, 1, 2, 3, 4}, libapriltag_corners);
  vision::TagDetector refined({0, 1, 2, 3, 4});
  const auto tags = raw.detect(file.image);
  const auto tags_refined = refined.detect(file.image);
  ASSERT_EQ(tags.size(), 5u);
  ASSERT_EQ(tags_refined.size(), 5u);
  double worst_raw = 0, sum_sq_refined = 0;
  for (std::size_t i = 0; i < tags.size(); ++i) {
    const auto& ref = reference.at(tags[i].id);
    ASSERT_EQ(tags_refined[i].id, tags[i].id);
    for (int k = 0; k < 4; ++k) {
      worst_raw = std::max(worst_raw, (tags[i].corners_px[k] - ref[k]).norm());
      sum_sq_refined += (tags_refined[i].corners_px[k] - ref[k]).squaredNorm();
    }
  }
  const double rms_refined = std::sqrt(sum_sq_refined / 20.0);
  std::cout << "ViSP benchmark render: libapriltag corners worst " << worst_raw << " px from ViSP's, refined RMS "
            << rms_refined << " px\n";
  EXPECT_LT(worst_raw, 0.01) << "the same libapriltag corners through pointcal's colour (RGBA) path";
  EXPECT_LT(rms_refined, 0.15) << "the default detector refines them; it stays close";
}

}  // namespace
