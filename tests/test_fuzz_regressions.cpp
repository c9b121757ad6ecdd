// Every input kept in tests/fuzz-regressions/<harness>/ (edge cases of the
// readers and whatever the fuzzers of tests/fuzz, `make fuzz`, crashed on)
// goes through the same normal reader the commands use, and must end as its
// first line says: `# expect: parses`, or `# expect: error: TEXT` (a
// datasets::FileError whose message contains TEXT: key path and what was
// expected). An input without that line (a raw crash input) must end in a
// clean error; images (detect) are decoded or refused. Never a crash or
// another exception. The seed corpus
// (tests/fuzz/corpus/<harness>/) is valid input and must parse. Every
// harness has at least one input, so no case passes on an empty folder.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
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

// Outcome of one input: parsed, or the message of a clean error; anything
// else fails the test.
struct Outcome {
  bool parsed = false;
  std::string error;
};
using Reader = std::function<Outcome(const fs::path&)>;

Outcome clean(const std::function<void()>& read, const fs::path& input) {
  try {
    read();
    return {true, ""};
  } catch (const datasets::FileError& e) {
    return {false, e.what()};
  } catch (const std::exception& e) {
    ADD_FAILURE() << input << ": not a FileError: " << e.what();
    return {false, ""};
  }
}

// The `# expect:` line of a text input, if any.
std::optional<std::string> expectation(const fs::path& input) {
  std::ifstream in(input);
  std::string first;
  std::getline(in, first);
  const std::string tag = "# expect: ";
  if (first.rfind(tag, 0) != 0) return std::nullopt;
  return first.substr(tag.size());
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
         const Outcome outcome = clean([&] { datasets::dataset_to_yaml(datasets::read_dataset(dir)); }, f);
         fs::remove_all(dir);
         return outcome;
       }},
      {"detect",
       [](const fs::path& f) {
         const vision::ImageFile file = vision::read_image_file(f);
         if (file.image.empty()) {
           EXPECT_FALSE(file.problem.empty()) << f << ": no image and no reason";
           return Outcome{false, file.problem};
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
         } catch (const std::invalid_argument& e) {
           return Outcome{false, e.what()};
         } catch (const std::exception& e) {
           ADD_FAILURE() << f << ": " << e.what();
         }
         return Outcome{true, ""};
       }},
  };
  return r;
}

class FuzzRegressions : public ::testing::TestWithParam<std::string> {};

TEST_P(FuzzRegressions, EachInputEndsAsItsExpectationSaysAndSeedsParse) {
  const Reader& read = readers().at(GetParam());
  const std::vector<fs::path> regressions = files_in(kRegressions / GetParam());
  const std::vector<fs::path> seeds = files_in(kCorpus / GetParam());
  ASSERT_FALSE(regressions.empty() && seeds.empty()) << "no input for harness " << GetParam();
  for (const auto& f : regressions) {
    SCOPED_TRACE(f.string());
    const Outcome outcome = read(f);
    // Images carry no expectation line: decoded or refused, never an exception (checked in the reader).
    if (GetParam() == "detect") continue;
    const std::optional<std::string> expected = expectation(f);
    if (!expected) {
      EXPECT_FALSE(outcome.parsed) << f << ": a crash input without '# expect:' must end in a clean error";
    } else if (*expected == "parses") {
      EXPECT_TRUE(outcome.parsed) << f << ": expected to parse, got: " << outcome.error;
    } else {
      const std::string tag = "error: ";
      ASSERT_EQ(expected->rfind(tag, 0), 0u) << f << ": '# expect:' takes 'parses' or 'error: TEXT'";
      EXPECT_FALSE(outcome.parsed) << f << ": expected an error";
      EXPECT_NE(outcome.error.find(expected->substr(tag.size())), std::string::npos)
          << f << ": expected an error containing '" << expected->substr(tag.size()) << "', got '" << outcome.error << "'";
      // read_dataset reads DIR/dataset.yaml (a copy of the input).
      const std::string file = GetParam() == "dataset" ? std::string("dataset.yaml") : f.string();
      EXPECT_NE(outcome.error.find(file), std::string::npos) << f << ": the error does not name the file";
    }
  }
  for (const auto& f : seeds) {
    SCOPED_TRACE(f.string());
    EXPECT_TRUE(read(f).parsed) << f << ": a seed must be valid input";
  }
}

INSTANTIATE_TEST_SUITE_P(Harnesses, FuzzRegressions,
                         ::testing::Values("robot", "camera", "fixture", "laser", "dataset", "detect"));

}  // namespace
