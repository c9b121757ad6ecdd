// libFuzzer harness for `pointcal detect` on arbitrary image bytes: the
// command's decode (vision::read_image_file, grey) and then what it runs on the image:
// tag detection restricted to the default fixture's tags, the fixture pose
// from them, the single-image laser spot, and the pair version against the
// mirrored image. A non-image must be refused by the decoder (empty Mat);
// a decoded image of any size and content must go through without a crash,
// a sanitizer report or an exception other than std::invalid_argument.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <stdexcept>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "pointcal/datasets/section_files.hpp"
#include "pointcal/vision/fixture_pose.hpp"
#include "pointcal/vision/image_file.hpp"
#include "pointcal/vision/laser_spot.hpp"
#include "pointcal/vision/tag_detector.hpp"
#include "fuzz_input.hpp"

namespace {

const pointcal::kinematics::Fixture& fixture() {
  static const auto f = pointcal::datasets::load_fixture_file(POINTCAL_SOURCE_DIR "/data/fixtures/dual-psd.yaml");
  return f;
}

// The default scenario's intrinsics, scaled to the decoded image's size (the
// command refuses a camera file that does not match the image).
pointcal::vision::CameraModel camera_for(const cv::Mat& image) {
  pointcal::vision::CameraModel camera;
  camera.width_px = image.cols;
  camera.height_px = image.rows;
  const double scale = image.cols / 1280.0;
  camera.fx_px = camera.fy_px = 1100.0 * scale;
  camera.cx_px = 0.5 * (image.cols - 1);
  camera.cy_px = 0.5 * (image.rows - 1);
  return camera;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = pointcal::fuzz::write_input(data, size, "image");
  const pointcal::vision::ImageFile file = pointcal::vision::read_image_file(path);
  if (file.image.empty()) {
    if (file.problem.empty()) {
      std::fprintf(stderr, "fuzz_detect: no image and no reason\n");
      std::abort();
    }
    return 0;  // the command's one-line "not an image" error
  }
  const cv::Mat& image = file.image;
  try {
    pointcal::vision::TagDetector detector(fixture());
    const auto tags = detector.detect(image);
    const auto pose = pointcal::vision::estimate_fixture_pose(camera_for(image), fixture(), tags);
    if ((pose.status == pointcal::vision::PoseStatus::ok) && !pose.T_camera_fixture.matrix().allFinite()) {
      std::fprintf(stderr, "fuzz_detect: pose ok but not finite\n");
      std::abort();
    }
    (void)pointcal::vision::find_laser_spot_single(image, tags);
    cv::Mat mirrored;
    cv::flip(image, mirrored, 1);
    (void)pointcal::vision::find_laser_spot(image, mirrored);
  } catch (const std::invalid_argument&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_detect: escaped exception: %s\n", e.what());
    std::abort();
  }
  return 0;
}
