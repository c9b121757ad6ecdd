// `pointcal export RESULT_DIR --format F --out FILE` end to end, through the
// built binary: the robot found from result.yaml's `dataset` key, each
// format written, a rejected or verdict-less result refused with one line
// and no file, a result whose dataset cannot be found refused with the fix.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include <yaml-cpp/yaml.h>

#include "command_runner.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/result_file.hpp"
#include "pointcal/datasets/urdf_robot.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"

using namespace pointcal;
using test::run_pointcal;

namespace {

const std::filesystem::path kSample =
    std::filesystem::path(POINTCAL_SOURCE_DIR) / "datasets" / "samples" / "irb120-dual-psd";
const std::filesystem::path kRobots = std::filesystem::path(POINTCAL_SOURCE_DIR) / "data" / "robots";

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// A calibrated copy of the sample: DIR/dataset (copied) and DIR/out (calibrate's output).
std::filesystem::path calibrated_sample(const std::string& name, bool urdf_robot = false) {
  const auto dir = std::filesystem::temp_directory_path() / ("pointcal_test_export_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "dataset");
  std::string text = read_text(kSample / "dataset.yaml");
  if (urdf_robot) {  // the same arm in its URDF form
    const std::size_t robot = text.find("robot:\n"), laser = text.find("laser:\n");
    text.replace(robot, laser - robot, "robot: {urdf: " + (kRobots / "irb120.urdf").string() + ", tip_link: tool0}\n");
  }
  std::ofstream(dir / "dataset" / "dataset.yaml") << text;
  const auto outcome = run_pointcal({"calibrate", (dir / "dataset").string(), "--out", (dir / "out").string(),
                                     "--folds", "0"}, 300.0);
  EXPECT_TRUE(outcome.exited && outcome.status == 0) << outcome.err;
  return dir;
}

}  // namespace

TEST(ExportCommand, WritesEveryFormatForTheDatasetsRobot) {
  const auto dir = calibrated_sample("formats");
  const datasets::ResultFile result = datasets::read_result_file(dir / "out" / "result.yaml");
  ASSERT_EQ(result.status, "accepted");
  EXPECT_EQ(result.extra.at("dataset").as<std::string>(), "../dataset") << "siblings: a relative link";
  for (const std::string format : {"urdf", "ur", "abb", "yaml", "csv"}) {
    const auto file = dir / ("export." + format);
    const auto outcome = run_pointcal({"export", (dir / "out").string(), "--format", format, "--out", file.string()});
    ASSERT_TRUE(outcome.exited && outcome.status == 0) << format << ": " << outcome.err;
    EXPECT_TRUE(outcome.err.empty()) << outcome.err;
    ASSERT_TRUE(std::filesystem::exists(file)) << format;
  }
  // The generated URDF is the calibrated model of the dataset's robot.
  const kinematics::RobotModel robot = datasets::read_dataset(dir / "dataset").robot;
  const kinematics::RobotModel back =
      datasets::read_urdf_robot_text(read_text(dir / "export.urdf"), "export.urdf", "base", "flange");
  std::mt19937 rng(3);
  for (int k = 0; k < 50; ++k) {
    Eigen::VectorXd q(robot.joint_count());
    for (int i = 0; i < q.size(); ++i)
      q[i] = std::uniform_real_distribution<double>(robot.joints[i].min_rad, robot.joints[i].max_rad)(rng);
    const Eigen::Isometry3d a = kinematics::flange_pose(back, q);
    const Eigen::Isometry3d b = kinematics::flange_pose(robot, q, result.joint_offsets_rad);
    EXPECT_LE((a.translation() - b.translation()).norm(), 1e-9);
  }
  // The yaml table carries the result's offsets bit for bit.
  const YAML::Node table = YAML::LoadFile((dir / "export.yaml").string());
  for (int i = 0; i < robot.joint_count(); ++i)
    EXPECT_EQ(table["joints"][i]["offset_rad"].as<double>(), result.joint_offsets_rad[i]);
}

TEST(ExportCommand, UrdfOfAUrdfRobotIsCalibratedUrdf) {
  const auto dir = calibrated_sample("urdf", true);
  ASSERT_TRUE(std::filesystem::exists(dir / "out" / "calibrated.urdf"));
  const auto file = dir / "export.urdf";
  const auto outcome = run_pointcal({"export", (dir / "out").string(), "--format", "urdf", "--out", file.string()});
  ASSERT_TRUE(outcome.exited && outcome.status == 0) << outcome.err;
  EXPECT_EQ(read_text(file), read_text(dir / "out" / "calibrated.urdf"));
}

TEST(ExportCommand, RefusesARejectedResultAndOneWithoutVerdict) {
  const auto dir = calibrated_sample("refuse");
  datasets::ResultFile result = datasets::read_result_file(dir / "out" / "result.yaml");
  result.status = "rejected";
  result.rejection = "the fit is implausible (test)";
  datasets::write_result_file(dir / "out" / "result.yaml", result);
  const auto file = dir / "export.abb";
  auto outcome = run_pointcal({"export", (dir / "out").string(), "--format", "abb", "--out", file.string()});
  EXPECT_TRUE(outcome.exited && outcome.status == 3) << outcome.status << " " << outcome.err;
  EXPECT_EQ(outcome.error_lines(), 1) << outcome.err;
  EXPECT_NE(outcome.err.find("REJECTED"), std::string::npos) << outcome.err;
  EXPECT_FALSE(std::filesystem::exists(file));

  // A version-1 file written before verdicts: no status key.
  std::string text = read_text(dir / "out" / "result.yaml");
  for (const char* key : {"status:", "rejection:", "outliers:"}) {
    const std::size_t at = text.find(std::string("\n") + key);
    ASSERT_NE(at, std::string::npos) << key;
    text.erase(at + 1, text.find('\n', at + 1) - at);
  }
  std::ofstream(dir / "out" / "result.yaml") << text;
  outcome = run_pointcal({"export", (dir / "out").string(), "--format", "abb", "--out", file.string()});
  EXPECT_TRUE(outcome.exited && outcome.status == 1) << outcome.status << " " << outcome.err;
  EXPECT_NE(outcome.err.find("status"), std::string::npos) << outcome.err;
  EXPECT_FALSE(std::filesystem::exists(file));
}

TEST(ExportCommand, ADatasetThatMovedIsAskedFor) {
  const auto dir = calibrated_sample("moved");
  std::filesystem::rename(dir / "dataset", dir / "elsewhere");
  const auto file = dir / "export.csv";
  auto outcome = run_pointcal({"export", (dir / "out").string(), "--format", "csv", "--out", file.string()});
  EXPECT_TRUE(outcome.exited && outcome.status == 1) << outcome.err;
  EXPECT_EQ(outcome.error_lines(), 1) << outcome.err;
  EXPECT_NE(outcome.err.find("--dataset"), std::string::npos) << outcome.err;
  EXPECT_FALSE(std::filesystem::exists(file));
  outcome = run_pointcal({"export", (dir / "out").string(), "--format", "csv", "--out", file.string(), "--dataset",
                          (dir / "elsewhere").string()});
  EXPECT_TRUE(outcome.exited && outcome.status == 0) << outcome.err;
  EXPECT_TRUE(std::filesystem::exists(file));
  // --robot of another arm: the joint counts differ, refused.
  outcome = run_pointcal({"export", (dir / "out").string(), "--format", "csv", "--out", (dir / "x.csv").string(),
                          "--robot", (kRobots / "panda-mdh.yaml").string()});
  EXPECT_TRUE(outcome.exited && outcome.status == 1) << outcome.err;
  EXPECT_NE(outcome.err.find("not of this robot"), std::string::npos) << outcome.err;
}

TEST(ExportCommand, UnknownFormatIsOneLine) {
  const auto dir = calibrated_sample("format");
  const auto outcome =
      run_pointcal({"export", (dir / "out").string(), "--format", "kuka", "--out", (dir / "x").string()});
  EXPECT_TRUE(outcome.exited && outcome.status == 1) << outcome.err;
  EXPECT_EQ(outcome.error_lines(), 1) << outcome.err;
  EXPECT_NE(outcome.err.find("--format"), std::string::npos) << outcome.err;
}
