// Every kind of YAML pointcal writes, read by PyYAML (YAML 1.1, as ROS tools
// read it) and by yaml-cpp (YAML 1.2), must give the same scalars, floats to
// the bit (CONTRACT.md §1): dataset.yaml and simulation.yaml from `simulate`,
// result.yaml from `calibrate`, `detect` and `fk` output, montecarlo.yaml,
// and the writers called directly with awkward values. The binary under test
// is build/app/pointcal, or $POINTCAL_YAML_TEST_BINARY when set (to run the
// same check on another build, e.g. the one before this test existed).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include "command_runner.hpp"
#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/result_file.hpp"
#include "pointcal/datasets/yaml_scalars.hpp"
#include "yaml_readers.hpp"

namespace fs = std::filesystem;
using namespace pointcal;

namespace {

const fs::path kSource = POINTCAL_SOURCE_DIR;

std::string binary() {
  const char* other = std::getenv("POINTCAL_YAML_TEST_BINARY");
  return other && *other ? other : test::pointcal_binary();
}

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) / ("pointcal_yaml_readers_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_text(const fs::path& file, const std::string& text) { std::ofstream(file, std::ios::binary) << text; }

// The default scenario with a short session: 2 + 2 + 8 poses.
fs::path short_scenario(const fs::path& dir) {
  std::string text = read_text(kSource / "data/scenarios/irb120-dual-psd.yaml");
  const std::string poses = "poses_per_target: {A: 4, B: 4, P: 40}";
  const auto at = text.find(poses);
  EXPECT_NE(at, std::string::npos) << "the default scenario's poses_per_target changed";
  if (at != std::string::npos) text.replace(at, poses.size(), "poses_per_target: {A: 2, B: 2, P: 8}");
  write_text(dir / "scenario.yaml", text);
  return dir / "scenario.yaml";
}

test::CommandOutcome run(const std::vector<std::string>& args, double timeout_s = 300.0) {
  return test::run_command(binary(), args, timeout_s);
}

// Runs the two readers on `file` and fails the test with every disagreement.
void expect_readers_agree(const fs::path& file) {
  ASSERT_TRUE(fs::exists(file)) << file;
  const std::vector<std::string> lines = test::reader_disagreements(file);
  EXPECT_TRUE(lines.empty()) << file.string() << ": " << test::summary_of(lines);
}

}  // namespace

TEST(YamlNumberFormat, ShortestDigitsAlwaysWithAPoint) {
  EXPECT_EQ(datasets::yaml_double(2e-4), "2.0e-04");
  EXPECT_EQ(datasets::yaml_double(1e-5), "1.0e-05");
  EXPECT_EQ(datasets::yaml_double(0.0), "0.0");
  EXPECT_EQ(datasets::yaml_double(-0.0), "-0.0");
  EXPECT_EQ(datasets::yaml_double(1100.0), "1100.0");
  EXPECT_EQ(datasets::yaml_double(1e20), "1.0e+20");
  EXPECT_EQ(datasets::yaml_double(0.0012), "0.0012");
  EXPECT_EQ(datasets::yaml_double(-1.5707963267948966), "-1.5707963267948966");
  EXPECT_EQ(datasets::yaml_double(1.5e-5), "1.5e-05");
  for (double bad : {std::nan(""), std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()})
    EXPECT_THROW(datasets::yaml_double(bad), std::invalid_argument);
  // Strings that a plain scalar would turn into something else in one reader or the other.
  for (const char* text : {"on", "off", "no", "yes", "Y", "~", "null", "", "true", "1:30", "0x1f", "012", "2026-12-13",
                           "1e5", ".5", "-3", "<<", "="})
    EXPECT_TRUE(datasets::yaml_string_needs_quotes(text)) << text;
  for (const char* text : {"PSD1", "A", "images/f0000.png", "offsets", "not lit"})
    EXPECT_FALSE(datasets::yaml_string_needs_quotes(text)) << text;
}

TEST(YamlReaders, EveryCommandsFilesReadTheSameInPyYamlAndYamlCpp) {
  const fs::path dir = fresh_dir("commands");
  const fs::path scenario = short_scenario(dir);

  // simulate: dataset.yaml (records, PSD readings, noise, camera, ground truth, frames) and simulation.yaml.
  const auto sim = run({"simulate", "--scenario", scenario.string(), "--out", (dir / "sim").string(), "--save-images"});
  ASSERT_EQ(sim.status, 0) << sim.err;
  expect_readers_agree(dir / "sim/dataset.yaml");
  expect_readers_agree(dir / "sim/simulation.yaml");

  // calibrate: result.yaml (contract keys and the extra ones).
  const auto cal = run({"calibrate", (kSource / "datasets/samples/irb120-dual-psd").string(), "--out",
                        (dir / "cal").string()});
  ASSERT_TRUE(cal.status == 0 || cal.status == 3) << cal.err;
  expect_readers_agree(dir / "cal/result.yaml");
  // export: the offsets table and Universal Robots' kinematics file (read by ROS's Python tools).
  if (cal.status == 0) {
    for (const std::string format : {"yaml", "ur"}) {
      const auto exported = run({"export", (dir / "cal").string(), "--format", format, "--out",
                                 (dir / ("export-" + format + ".yaml")).string()});
      ASSERT_EQ(exported.status, 0) << exported.err;
      expect_readers_agree(dir / ("export-" + format + ".yaml"));
    }
  }
  // calibrate on the dataset just simulated, which has frames (vision keys of result.yaml).
  const auto cal2 = run({"calibrate", (dir / "sim").string(), "--out", (dir / "cal-sim").string()});
  ASSERT_TRUE(cal2.status == 0 || cal2.status == 3) << cal2.err;
  expect_readers_agree(dir / "cal-sim/result.yaml");

  // detect and fk print YAML on standard output.
  const fs::path frames = kSource / "datasets/samples/irb120-dual-psd-frames";
  {
    YAML::Node section;
    section["camera"] = YAML::LoadFile((frames / "dataset.yaml").string())["camera"];
    YAML::Emitter e;
    e << section;
    write_text(dir / "camera.yaml", std::string(e.c_str()) + "\n");
  }
  const auto detect = run({"detect", (frames / "images/f0000.png").string(), "--camera", (dir / "camera.yaml").string(),
                           "--fixture", (kSource / "data/fixtures/dual-psd.yaml").string()});
  ASSERT_EQ(detect.status, 0) << detect.err;
  write_text(dir / "detect.yaml", detect.out);
  expect_readers_agree(dir / "detect.yaml");
  const auto fk = run({"fk", "--robot", (kSource / "data/robots/irb120.yaml").string(), "--joints",
                       "0,0.1,-0.2,0.0002,1e-5,0"});
  ASSERT_EQ(fk.status, 0) << fk.err;
  write_text(dir / "fk.yaml", fk.out);
  expect_readers_agree(dir / "fk.yaml");

  // montecarlo: montecarlo.yaml from two trials of the default scenario (records aligned on the truth: quick).
  const auto mc = run({"montecarlo", "--scenario", (kSource / "data/scenarios/irb120-dual-psd.yaml").string(), "--trials",
                       "2", "--out", (dir / "mc").string()});
  ASSERT_EQ(mc.status, 0) << mc.err;
  expect_readers_agree(dir / "mc/montecarlo.yaml");
}

TEST(YamlReaders, WritersWithAwkwardValuesReadTheSameInBoth) {
  const fs::path dir = fresh_dir("writers");
  datasets::Dataset dataset = datasets::read_dataset(kSource / "datasets/samples/irb120-dual-psd");
  ASSERT_FALSE(dataset.records.empty());
  // Doubles of every magnitude, drawn as random bit patterns, plus the edge cases.
  std::mt19937_64 rng(17);
  std::vector<double> values{0.0, -0.0, 1e20, -1e-20, 2e-4, 5e-324, std::numeric_limits<double>::max(),
                             std::numeric_limits<double>::min(), 0.1, 1.0 / 3.0, 1e16, 123456789012345678.0, 1.0};
  while (values.size() < 600) {
    const double v = std::bit_cast<double>(rng());
    if (std::isfinite(v)) values.push_back(v);
  }
  std::size_t k = 0;
  const auto next = [&]() { return values[k++ % values.size()]; };
  for (records::Record& r : dataset.records) {
    for (Eigen::Index j = 0; j < r.joints.size(); ++j) r.joints[j] = next();
    for (auto& [id, reading] : r.psd) {
      reading.x_mm = next();
      reading.y_mm = next();
      reading.intensity = next();
    }
    records::AlignmentLog log;
    log.moves = 3;
    log.seconds = next();
    log.error_mm = {next(), next(), 0.0};
    log.faults = {{"on", "1:30"}, {"no", "2026-12-13"}, {"0x1f", "timeout: no reply # after 2.0 s"}};
    r.alignment = log;
    r.time = "2026-12-13T18:00:00Z";
  }
  dataset.noise = records::HardwareNoise{1e-5, 0.0};
  vision::CameraModel camera;
  camera.width_px = 1280;
  camera.height_px = 1024;
  camera.fx_px = 1100.0;
  camera.fy_px = 1100.0;
  camera.cx_px = 639.5;
  camera.cy_px = 511.5;
  camera.distortion = {-0.08, 0.05, 2e-4, -3e-4, 0.0};
  dataset.camera = camera;
  dataset.frames = {{"images/on.png", dataset.records.front().joints, true},
                    {"images/off.png", dataset.records.front().joints, false}};
  dataset.ground_truth = datasets::GroundTruth{Eigen::VectorXd::Constant(6, 1e-5), Eigen::Isometry3d::Identity()};
  write_text(dir / "dataset.yaml", datasets::dataset_to_yaml(dataset));
  expect_readers_agree(dir / "dataset.yaml");
  // And pointcal's reader gives the same doubles back (the records' joints).
  const datasets::YamlNode written = datasets::YamlNode::load_file(dir / "dataset.yaml");
  const Eigen::VectorXd joints0 = written["records"].at(0)["joints"].as_doubles();
  EXPECT_EQ(joints0, dataset.records.front().joints);
  EXPECT_EQ(written["frames"].at(0)["laser"].as_string(), "on");

  datasets::ResultFile result;
  result.joint_offsets_rad = Eigen::VectorXd::Zero(6);
  result.joint_offsets_rad << 0.0, 2e-4, -3e-5, 1e-20, 0.1, 7.0;
  result.joint_offsets_sigma_rad = {std::nullopt, 1e-5, 2e-6, 3e-7, 0.0, 1.0};
  result.identifiable = {false, true, true, true, true, true};
  result.residual_rms_mm = 2e-3;
  result.records_used = 24;
  result.method = "offsets";
  result.status = "accepted";
  YAML::Node correlation;
  correlation["first"] = datasets::yaml_string_node("no");
  correlation["rho"] = datasets::yaml_double_node(1.0);
  result.extra["strong_correlations"].push_back(correlation);
  result.extra["reduced_chi2"] = datasets::yaml_double_node(1e-5);
  result.extra["warnings"].push_back(datasets::yaml_string_node("on"));
  result.extra["iterations"] = 12;
  datasets::write_result_file(dir / "result.yaml", result);
  expect_readers_agree(dir / "result.yaml");
  const datasets::ResultFile read = datasets::read_result_file(dir / "result.yaml");
  EXPECT_EQ(read.joint_offsets_rad, result.joint_offsets_rad);
  EXPECT_EQ(read.extra.at("warnings")[0].as<std::string>(), "on");
}

TEST(YamlReaders, NonFiniteNumbersAreNeverWritten) {
  datasets::Dataset dataset = datasets::read_dataset(kSource / "datasets/samples/irb120-dual-psd");
  dataset.ground_truth = datasets::GroundTruth{Eigen::VectorXd::Constant(6, std::nan("")), Eigen::Isometry3d::Identity()};
  EXPECT_THROW(datasets::dataset_to_yaml(dataset), std::invalid_argument);
  YAML::Emitter out;
  EXPECT_THROW(datasets::emit_double(out, std::numeric_limits<double>::infinity()), std::invalid_argument);
}

// A tool more than a test: the disagreements on files named in
// $POINTCAL_YAML_TEST_FILES (colon-separated), e.g. files an older build
// wrote. Skipped when unset.
TEST(YamlReaders, FilesNamedInTheEnvironment) {
  const char* files = std::getenv("POINTCAL_YAML_TEST_FILES");
  if (!files || !*files) GTEST_SKIP() << "POINTCAL_YAML_TEST_FILES not set";
  std::stringstream list(files);
  for (std::string file; std::getline(list, file, ':');)
    if (!file.empty()) expect_readers_agree(file);
}
