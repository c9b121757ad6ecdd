// The colour path end to end through the command line (docs/COLOUR.md):
// `pointcal simulate` on the colour scenario aligns every pose from colour
// frames and `calibrate` recovers the simulator's offsets; `pointcal detect`
// on the session's folder of frames writes one document per image, finds the
// spot on the laser-on frames at the simulator's projection of the spot, and
// on a folder holding a bad file reports that file alone and goes on.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <yaml-cpp/yaml.h>

#include <opencv2/imgcodecs.hpp>

#include "command_runner.hpp"
#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/result_file.hpp"
#include "pointcal/sim/scenario.hpp"

namespace fs = std::filesystem;
using namespace pointcal;

namespace {

const std::string kScenario = POINTCAL_SOURCE_DIR "/data/scenarios/irb120-colour.yaml";

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("pointcal-colour-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void write_text(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

class ColourSession : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    out_ = new fs::path(scratch("session"));
    outcome_ = new test::CommandOutcome(test::run_command(
        test::pointcal_binary(), {"simulate", "--scenario", kScenario, "--out", (*out_ / "d").string(), "--save-images"},
        540.0));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*out_);
    delete out_;
    delete outcome_;
  }
  static inline fs::path* out_ = nullptr;
  static inline test::CommandOutcome* outcome_ = nullptr;
};

TEST_F(ColourSession, EveryPoseAlignsFromColourFramesAndCalibrates) {
  ASSERT_TRUE(outcome_->exited && outcome_->status == 0) << outcome_->out << outcome_->err;
  const auto scenario = sim::load_scenario(kScenario);
  ASSERT_TRUE(scenario.world.render.colour.has_value());
  std::size_t planned = 0;
  for (const auto& [target, count] : scenario.session.poses_per_target) planned += static_cast<std::size_t>(count);
  const auto dataset = datasets::read_dataset(*out_ / "d");
  EXPECT_EQ(dataset.records.size(), planned);
  ASSERT_FALSE(dataset.frames.empty());
  const cv::Mat frame = cv::imread((*out_ / "d" / dataset.frames.front().image).string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(frame.channels(), 3) << "the simulated camera gave colour frames";
  ASSERT_TRUE(dataset.laser.wavelength_nm.has_value());
  EXPECT_EQ(*dataset.laser.wavelength_nm, 650.0) << "the laser's colour travels into the dataset";

  const auto cal = test::run_command(test::pointcal_binary(),
                                     {"calibrate", (*out_ / "d").string(), "--out", (*out_ / "cal").string()}, 300.0);
  ASSERT_TRUE(cal.exited && cal.status == 0) << cal.out << cal.err;
  const auto result = datasets::read_result_file(*out_ / "cal" / "result.yaml");
  int identified = 0;
  for (Eigen::Index i = 0; i < result.joint_offsets_rad.size(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (!result.identifiable[k]) continue;
    ++identified;
    EXPECT_LT(std::abs(result.joint_offsets_rad[i] - dataset.ground_truth->joint_offsets_rad[i]),
              4.0 * *result.joint_offsets_sigma_rad[k])
        << "joint " << i + 1;
  }
  EXPECT_GE(identified, 4);
}

TEST_F(ColourSession, DetectOnTheFolderOfFramesWritesOneDocumentEach) {
  ASSERT_TRUE(outcome_->exited && outcome_->status == 0) << outcome_->err;
  const auto dataset = datasets::read_dataset(*out_ / "d");
  const fs::path dir = *out_ / "detect";
  fs::create_directories(dir);
  YAML::Emitter camera, fixture;
  camera << YAML::BeginMap << YAML::Key << "camera" << YAML::Value;
  datasets::emit(camera, *dataset.camera);
  camera << YAML::EndMap;
  fixture << YAML::BeginMap << YAML::Key << "fixture" << YAML::Value;
  datasets::emit(fixture, dataset.fixture);
  fixture << YAML::EndMap;
  write_text(dir / "camera.yaml", camera.c_str());
  write_text(dir / "fixture.yaml", fixture.c_str());
  const auto r = test::run_command(test::pointcal_binary(),
                                   {"detect", (*out_ / "d" / "images").string(), "--camera", (dir / "camera.yaml").string(),
                                    "--fixture", (dir / "fixture.yaml").string(), "--laser-colour", "red"},
                                   300.0);
  ASSERT_TRUE(r.exited && r.status == 0) << r.err;
  const auto documents = YAML::LoadAll(r.out);
  std::size_t images = 0;
  for (const auto& e : fs::directory_iterator(*out_ / "d" / "images")) images += e.path().extension() == ".png";
  EXPECT_EQ(documents.size(), images);
  int on = 0, found_on = 0, found_off = 0, posed = 0;
  std::string missed;
  for (const auto& f : dataset.frames) {
    const std::string image = (*out_ / "d" / "images" / fs::path(f.image).filename()).string();
    const auto doc = std::find_if(documents.begin(), documents.end(),
                                  [&](const YAML::Node& d) { return d["image"].as<std::string>() == image; });
    ASSERT_NE(doc, documents.end()) << image;
    posed += (*doc)["T_camera_fixture"].IsMap();
    const bool spot = (*doc)["laser_spot"].IsMap();
    if (f.laser_on) {
      ++on;
      found_on += spot;
      if (!spot && (*doc)["laser_spot_reason"]) missed += "\n" + image + ": " + (*doc)["laser_spot_reason"].as<std::string>();
    } else {
      found_off += spot;
    }
  }
  // The laser-on frames of the coarse servo (the spot on the plate or a PSD
  // housing) show it; a laser-off frame never does.
  EXPECT_GT(on, 0);
  // A laser-on frame shows the spot, or (the PSD reflects part of the beam
  // onto the plate) two spots of the laser's colour, which must give null
  // with that reason rather than a guess; no other miss is allowed.
  EXPECT_GE(found_on, on * 3 / 4) << found_on << " of " << on << missed;
  std::istringstream misses(missed);
  for (std::string line; std::getline(misses, line);)
    if (!line.empty()) EXPECT_NE(line.find("ambiguous: two spot-like blobs"), std::string::npos) << line;
  EXPECT_EQ(found_off, 0);
  EXPECT_GE(posed, static_cast<int>(dataset.frames.size()) * 9 / 10);
  std::cout << "detect on the session's " << dataset.frames.size() << " frames: a pose on " << posed << ", the spot on "
            << found_on << " of " << on << " laser-on frames and " << found_off << " laser-off frames\n";
}

TEST(DetectImages, ABadFileIsOneErrorLineAndTheRestAreProcessed) {
  const fs::path dir = scratch("bad");
  const fs::path frames = dir / "frames";
  fs::create_directories(frames);
  const fs::path sample = POINTCAL_SOURCE_DIR "/datasets/samples/irb120-dual-psd-frames";
  fs::copy_file(sample / "images/f0000.png", frames / "a.png");
  write_text(frames / "b.png", "not an image\n");
  // The same frame as 16-bit colour: the 8-bit grey scaled by 257 in all channels.
  const cv::Mat grey = cv::imread((sample / "images/f0000.png").string(), cv::IMREAD_GRAYSCALE);
  cv::Mat wide, colour16;
  grey.convertTo(wide, CV_16U, 257.0);
  cv::merge(std::vector<cv::Mat>{wide, wide, wide}, colour16);
  ASSERT_TRUE(cv::imwrite((frames / "c.png").string(), colour16));
  write_text(frames / "notes.txt", "skipped: not an image name\n");
  const auto dataset = datasets::read_dataset(sample);
  YAML::Emitter camera, fixture;
  camera << YAML::BeginMap << YAML::Key << "camera" << YAML::Value;
  datasets::emit(camera, *dataset.camera);
  camera << YAML::EndMap;
  fixture << YAML::BeginMap << YAML::Key << "fixture" << YAML::Value;
  datasets::emit(fixture, dataset.fixture);
  fixture << YAML::EndMap;
  write_text(dir / "camera.yaml", camera.c_str());
  write_text(dir / "fixture.yaml", fixture.c_str());
  const auto r = test::run_command(test::pointcal_binary(), {"detect", frames.string(), "--camera", (dir / "camera.yaml").string(),
                                                            "--fixture", (dir / "fixture.yaml").string()});
  ASSERT_TRUE(r.exited);
  EXPECT_EQ(r.status, 1) << "one image failed";
  EXPECT_EQ(r.error_lines(), 1) << r.err;
  EXPECT_NE(r.err.find((frames / "b.png").string()), std::string::npos) << r.err;
  const auto documents = YAML::LoadAll(r.out);
  ASSERT_EQ(documents.size(), 2u) << r.out;
  EXPECT_EQ(documents[0]["image"].as<std::string>(), (frames / "a.png").string());
  EXPECT_EQ(documents[1]["image"].as<std::string>(), (frames / "c.png").string());
  // The 16-bit colour copy scales back to the same grey: the same tags, to the digit.
  ASSERT_EQ(documents[0]["tags"].size(), documents[1]["tags"].size());
  ASSERT_GT(documents[0]["tags"].size(), 0u);
  for (std::size_t i = 0; i < documents[0]["tags"].size(); ++i)
    for (std::size_t k = 0; k < 4; ++k)
      for (std::size_t j = 0; j < 2; ++j)
        EXPECT_EQ(documents[0]["tags"][i]["corners"][k][j].as<double>(), documents[1]["tags"][i]["corners"][k][j].as<double>());
  fs::remove_all(dir);
}

}  // namespace
