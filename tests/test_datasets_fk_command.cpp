// `pointcal fk` (CONTRACT.md §7) run as a process: its YAML output against
// forward kinematics of the in-code robot table, and its exit status and
// one-line error on bad input.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "command_runner.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "test_robots.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kIrb120 = std::string(POINTCAL_SOURCE_DIR) + "/data/robots/irb120.yaml";

using pointcal::test::CommandOutcome;

CommandOutcome run(const std::vector<std::string>& args) { return pointcal::test::run_pointcal(args); }

class FkCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    // Built with the rest of the project; a missing binary is a build problem, not a pass.
    ASSERT_TRUE(fs::exists(pointcal::test::pointcal_binary())) << pointcal::test::pointcal_binary() << " not built (cmake --build <dir> --target pointcal)";
  }
};

}  // namespace

TEST_F(FkCommand, PrintsTheFlangePoseOfTheInCodeTable) {
  const pointcal::kinematics::RobotModel robot = pointcal::test::irb120();
  for (const Eigen::VectorXd& q : {Eigen::VectorXd(Eigen::VectorXd::Zero(6)),
                                   Eigen::VectorXd((Eigen::VectorXd(6) << -0.5, 0.1, 0.2, -1e-3, 0.3, 1.2).finished())}) {
    std::string joints;
    for (int i = 0; i < 6; ++i) {
      char text[64];
      std::snprintf(text, sizeof text, "%.17g", q[i]);
      joints += (i ? "," : "") + std::string(text);
    }
    const CommandOutcome r = run({"fk", "--robot", kIrb120, "--joints", joints});
    ASSERT_EQ(r.status, 0) << r.err;
    const YAML::Node out = YAML::Load(r.out)["T_base_flange"];
    const Eigen::Vector3d t(out["translation"][0].as<double>(), out["translation"][1].as<double>(),
                            out["translation"][2].as<double>());
    const Eigen::Quaterniond quat(out["quat_wxyz"][0].as<double>(), out["quat_wxyz"][1].as<double>(),
                                  out["quat_wxyz"][2].as<double>(), out["quat_wxyz"][3].as<double>());
    const Eigen::Isometry3d expected = pointcal::kinematics::flange_pose(robot, q);
    EXPECT_LT((t - expected.translation()).norm(), 1e-9) << r.out;
    EXPECT_NEAR(quat.norm(), 1.0, 1e-15);
    EXPECT_LT((quat.toRotationMatrix() - expected.linear()).cwiseAbs().maxCoeff(), 1e-14) << r.out;
    EXPECT_GE(quat.w(), 0.0);
  }
  // q = 0 is ABB's tool0 at (374, 0, 630) mm.
  const CommandOutcome zero = run({"fk", "--robot", kIrb120, "--joints", "0,0,0,0,0,0"});
  const YAML::Node t = YAML::Load(zero.out)["T_base_flange"]["translation"];
  EXPECT_NEAR(t[0].as<double>(), 374, 1e-9);
  EXPECT_NEAR(t[2].as<double>(), 630, 1e-9);
}

TEST_F(FkCommand, WrongJointCountIsOneErrorLine) {
  const CommandOutcome r = run({"fk", "--robot", kIrb120, "--joints", "0,0,0,0,0"});
  EXPECT_NE(r.status, 0);
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_NE(r.err.find("has 6 joints, got 5 values"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST_F(FkCommand, NonNumberJointIsOneErrorLine) {
  for (const char* joints : {"0,0,abc,0,0,0", "0,0,nan,0,0,0", "0,0,,0,0,0", "0,0,1.5x,0,0,0"}) {
    const CommandOutcome r = run({"fk", "--robot", kIrb120, "--joints", joints});
    EXPECT_NE(r.status, 0) << joints;
    EXPECT_NE(r.err.find("--joints: value 3"), std::string::npos) << joints << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
}

TEST_F(FkCommand, BadRobotFileNamesFileAndKey) {
  const fs::path file = fs::temp_directory_path() / ("pointcal-fk-robot-" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(file) << "robot: {convention: dh, joints: [{d: 1, a: 0, alpha: 0, min: -1, max: 1}]}\n";
  const CommandOutcome r = run({"fk", "--robot", file.string(), "--joints", "0"});
  fs::remove(file);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find(file.string() + ": robot.joints[0].theta_offset: missing required key"), std::string::npos) << r.err;
}
