// The whole pipeline on robots other than the default IRB 120, through the
// command line and judged by the simulator's truth: a UR5 (no spherical
// wrist, numeric IK), a PUMA 560 in modified DH and a redundant 7-joint arm
// (data/scenarios/*-dual-psd.yaml). `pointcal simulate` must align nearly
// every planned pose and `pointcal calibrate` recover each identifiable
// offset within 4 sigma, with joint 1 (the fixture's yaw) and the last joint
// (the free laser mount's roll) reported as gauges whatever the joint count.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "command_runner.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/result_file.hpp"

namespace fs = std::filesystem;
using namespace pointcal;

namespace {

const fs::path kScenarios = fs::path(POINTCAL_SOURCE_DIR) / "data" / "scenarios";

struct ScratchDir {
  fs::path path;
  explicit ScratchDir(const std::string& name)
      : path(fs::temp_directory_path() / ("pointcal-robots-" + name + "-" + std::to_string(::getpid()))) {
    fs::remove_all(path);
  }
  ~ScratchDir() { fs::remove_all(path); }
};

class OtherRobot : public ::testing::TestWithParam<std::string> {};

TEST_P(OtherRobot, SimulateAndCalibrateRecoverTheTrueOffsets) {
  const ScratchDir dir(GetParam());
  const fs::path scenario = kScenarios / (GetParam() + "-dual-psd.yaml");
  const auto simulated =
      test::run_pointcal({"simulate", "--scenario", scenario.string(), "--out", (dir.path / "dataset").string()}, 300);
  ASSERT_TRUE(simulated.exited && simulated.status == 0) << simulated.err;
  // "simulate: A of P poses aligned, ..."
  int aligned = -1, planned = -1;
  const auto line = simulated.err.find(" poses aligned");
  ASSERT_NE(line, std::string::npos) << simulated.err;
  const auto start = simulated.err.rfind("simulate: ", line);
  ASSERT_NE(start, std::string::npos) << simulated.err;
  ASSERT_EQ(std::sscanf(simulated.err.c_str() + start, "simulate: %d of %d", &aligned, &planned), 2) << simulated.err;
  EXPECT_EQ(planned, 32) << simulated.err;
  EXPECT_GE(aligned, 29) << simulated.err;

  const datasets::Dataset dataset = datasets::read_dataset(dir.path / "dataset");
  ASSERT_TRUE(dataset.ground_truth.has_value());
  EXPECT_EQ(static_cast<int>(dataset.records.size()), aligned);
  const int n = dataset.robot.joint_count();

  const auto calibrated = test::run_pointcal(
      {"calibrate", (dir.path / "dataset").string(), "--out", (dir.path / "result").string(), "--folds", "0"}, 300);
  ASSERT_TRUE(calibrated.exited && calibrated.status == 0) << calibrated.err << calibrated.out;
  const datasets::ResultFile result = datasets::read_result_file(dir.path / "result" / "result.yaml");
  ASSERT_EQ(static_cast<int>(result.joint_offsets_rad.size()), n);
  EXPECT_FALSE(result.identifiable[0]) << "joint 1 is the fixture yaw's gauge";
  EXPECT_FALSE(result.identifiable[static_cast<std::size_t>(n - 1)]) << "the last joint is the free mount's gauge";
  int identified = 0;
  for (int i = 1; i + 1 < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    ASSERT_TRUE(result.identifiable[k]) << GetParam() << " joint " << i + 1;
    ASSERT_TRUE(result.joint_offsets_sigma_rad[k].has_value());
    const double sigma = *result.joint_offsets_sigma_rad[k];
    EXPECT_GT(sigma, 0.0);
    EXPECT_LT(sigma, 1e-4) << GetParam() << " joint " << i + 1 << ": the records identify it well";
    EXPECT_LT(std::abs(result.joint_offsets_rad[i] - dataset.ground_truth->joint_offsets_rad[i]), 4.0 * sigma)
        << GetParam() << " joint " << i + 1 << ": " << result.joint_offsets_rad[i] << " vs truth "
        << dataset.ground_truth->joint_offsets_rad[i] << ", sigma " << sigma;
    ++identified;
  }
  EXPECT_EQ(identified, n - 2);
}

INSTANTIATE_TEST_SUITE_P(Robots, OtherRobot, ::testing::Values("ur5", "puma560", "lbr7"));

TEST(OtherRobotSession, NoReachablePoseIsOneErrorNamingTheTargets) {
  // The UR5 asked to hold its laser 3 m from the PSDs: no candidate exists.
  const ScratchDir dir("unreachable");
  fs::create_directories(dir.path);
  std::ifstream in(kScenarios / "ur5-dual-psd.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string key = "\nsession:\n";
  const auto at = text.find(key);
  ASSERT_NE(at, std::string::npos);
  text.insert(at + key.size(), "  distance_range_mm: [3000, 3100]\n");
  const fs::path scenario = dir.path / "far.yaml";
  std::ofstream(scenario) << text;
  // The planner tries every candidate of every target before it gives up;
  // the IK refuses each at once by the arm's reach (under 1 s here, 7 s
  // before that check). The limit only guards against a hang.
  const auto outcome =
      test::run_pointcal({"simulate", "--scenario", scenario.string(), "--out", (dir.path / "dataset").string()}, 120);
  ASSERT_TRUE(outcome.exited) << "signal " << outcome.signal;
  EXPECT_NE(outcome.status, 0);
  EXPECT_EQ(outcome.error_lines(), 1) << outcome.err;
  EXPECT_NE(outcome.err.find("no pose could be planned"), std::string::npos) << outcome.err;
  EXPECT_NE(outcome.err.find("target A: 0 of 12"), std::string::npos) << outcome.err;
  EXPECT_NE(outcome.err.find("far.yaml"), std::string::npos) << outcome.err;
}

}  // namespace

// A UR10 whose links are as a real one's factory calibration stores them
// (truth.robot, data/scenarios/ur10-factory-dual-psd.yaml) while the pipeline
// is told the ideal table: the whole pipeline through the command line.
// Offsets alone cannot explain the records (exit 3); `--model full` can, and
// predicts the records it was not fitted on far better than offsets.
TEST(OtherRobotSession, Ur10WithItsFactoryLinkErrorsCalibratesOnlyWithTheFullModel) {
  const ScratchDir dir("ur10-factory");
  const fs::path scenario = kScenarios / "ur10-factory-dual-psd.yaml";
  const auto simulated =
      test::run_pointcal({"simulate", "--scenario", scenario.string(), "--out", (dir.path / "dataset").string()}, 300);
  ASSERT_TRUE(simulated.exited && simulated.status == 0) << simulated.err;
  const datasets::Dataset dataset = datasets::read_dataset(dir.path / "dataset");
  EXPECT_FALSE(dataset.ground_truth.has_value()) << "its offsets would describe the nominal arm, not this one";
  ASSERT_GE(dataset.records.size(), 20u) << simulated.err;

  const auto offsets = test::run_pointcal(
      {"calibrate", (dir.path / "dataset").string(), "--out", (dir.path / "offsets").string()}, 300);
  EXPECT_TRUE(offsets.exited && offsets.status == 3) << offsets.err << offsets.out;
  EXPECT_FALSE(fs::exists(dir.path / "offsets" / "calibrated.urdf"));

  const auto full = test::run_pointcal(
      {"calibrate", (dir.path / "dataset").string(), "--model", "full", "--out", (dir.path / "full").string()}, 300);
  ASSERT_TRUE(full.exited && full.status == 0) << full.err << full.out;
  const datasets::ResultFile result = datasets::read_result_file(dir.path / "full" / "result.yaml");
  EXPECT_EQ(result.status, "accepted");
  ASSERT_TRUE(result.extra.count("held_out_comparison"));
  const double full_mm = result.extra.at("held_out_comparison")["full_mm"].as<double>();
  const double offsets_mm = result.extra.at("held_out_comparison")["offsets_mm"].as<double>();
  std::printf("UR10 (factory table), %zu records: held out full %.4f mm, offsets %.4f mm\n", dataset.records.size(),
              full_mm, offsets_mm);
  EXPECT_LT(full_mm, 0.05);
  EXPECT_LT(full_mm, 0.05 * offsets_mm);
  EXPECT_TRUE(fs::exists(dir.path / "full" / "calibrated.urdf"));
  // export would drop the origin errors: refused, one error line.
  const auto exported = test::run_pointcal(
      {"export", (dir.path / "full").string(), "--format", "ur", "--out", (dir.path / "ur.yaml").string()}, 60);
  EXPECT_TRUE(exported.exited && exported.status != 0) << exported.out;
  EXPECT_FALSE(fs::exists(dir.path / "ur.yaml"));
}
