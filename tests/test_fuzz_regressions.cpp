// Every input the fuzzers (tests/fuzz, `make fuzz`) ever crashed on, kept in
// tests/fuzz-regressions/<harness>/, goes through the same normal reader the
// commands use and must end in a clean error (datasets::FileError; for
// images: refused by the decoder, or detected without an exception) or a
// valid result, never a crash or another exception. The seed corpus
// (tests/fuzz/corpus/<harness>/) is valid input and must parse.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/vision/fixture_pose.hpp"
#include "pointcal/vision/image_file.hpp"
#include "pointcal/vision/laser_spot.hpp"
#include "pointcal/vision/tag_detector.hpp"

namespace {

using namespace pointcal;
namespace fs = std::filesystem;

const fs::path kRegressions = POINTCAL_SOURCE_DIR "/tests/fuzz-regressions";
const fs::path kCorpus = POINTCAL_SOURCE_DIR "/tests/fuzz/corpus";

std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename() != "README.md") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

// Outcome of one input: true = parsed, false = clean error; anything else fails the test.
using Reader = std::function<bool(const fs::path&)>;

bool clean(const std::function<void()>& read, const fs::path& input) {
  try {
    read();
    return true;
  } catch (const datasets::FileError&) {
    return false;
  } catch (const std::exception& e) {
    ADD_FAILURE() << input << ": not a FileError: " << e.what();
    return false;
  }
}

const std::map<std::string, Reader>& readers() {
  static const std::map<std::string, Reader> r = {
      {"robot", [](const fs::path& f) { return clean([&] { datasets::load_robot_file(f); }, f); }},
      {"camera", [](const fs::path& f) { return clean([&] { datasets::load_camera_file(f); }, f); }},
      {"fixture", [](const fs::path& f) { return clean([&] { datasets::load_fixture_file(f); }, f); }},
      {"laser", [](const fs::path& f) { return clean([&] { datasets::load_laser_file(f); }, f); }},
      {"dataset",
       [](const fs::path& f) {
         const fs::path dir = fs::temp_directory_path() / ("pointcal-fuzz-regression-" + std::to_string(::getpid()));
         fs::create_directories(dir);
         fs::copy_file(f, dir / "dataset.yaml", fs::copy_options::overwrite_existing);
         const bool ok = clean([&] { datasets::dataset_to_yaml(datasets::read_dataset(dir)); }, f);
         fs::remove_all(dir);
         return ok;
       }},
      {"detect",
       [](const fs::path& f) {
         const vision::ImageFile file = vision::read_image_file(f);
         if (file.image.empty()) {
           EXPECT_FALSE(file.problem.empty()) << f << ": no image and no reason";
           return false;
         }
         const cv::Mat& image = file.image;
         static const auto fixture = datasets::load_fixture_file(POINTCAL_SOURCE_DIR "/data/fixtures/dual-psd.yaml");
         vision::CameraModel camera;
         camera.width_px = image.cols;
         camera.height_px = image.rows;
         camera.fx_px = camera.fy_px = 1100.0 * image.cols / 1280.0;
         camera.cx_px = 0.5 * (image.cols - 1);
         camera.cy_px = 0.5 * (image.rows - 1);
         try {
           vision::TagDetector detector(fixture);
           const auto tags = detector.detect(image);
           (void)vision::estimate_fixture_pose(camera, fixture, tags);
           (void)vision::find_laser_spot_single(image, tags);
         } catch (const std::invalid_argument&) {
           return false;
         } catch (const std::exception& e) {
           ADD_FAILURE() << f << ": " << e.what();
         }
         return true;
       }},
  };
  return r;
}

class FuzzRegressions : public ::testing::TestWithParam<std::string> {};

TEST_P(FuzzRegressions, CrashInputsEndInACleanErrorAndSeedsParse) {
  const Reader& read = readers().at(GetParam());
  for (const auto& f : files_in(kRegressions / GetParam())) {
    SCOPED_TRACE(f.string());
    (void)read(f);  // either way is fine; a crash or a stray exception is not
  }
  for (const auto& f : files_in(kCorpus / GetParam())) {
    SCOPED_TRACE(f.string());
    EXPECT_TRUE(read(f)) << f << ": a seed must be valid input";
  }
}

INSTANTIATE_TEST_SUITE_P(Harnesses, FuzzRegressions,
                         ::testing::Values("robot", "camera", "fixture", "laser", "dataset", "detect"));

}  // namespace
