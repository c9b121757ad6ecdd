// calibrated.urdf (CONTRACT.md §6, 1.1): the offsets folded into the joint
// origins of the input URDF. Read back, its FK at the raw readings must be
// the calibrated model's (FK at readings + offsets) to 1e-9 mm and 1e-12 rad,
// and every byte but the edited rpy attributes must be the input's.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>

#include "pointcal/datasets/calibrated_urdf.hpp"
#include "pointcal/datasets/urdf_robot.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"

using namespace pointcal;
using kinematics::RobotModel;

namespace {

const std::filesystem::path kRobots = std::filesystem::path(POINTCAL_SOURCE_DIR) / "data" / "robots";
const std::filesystem::path kPanda = std::filesystem::path(POINTCAL_SHARED_DIR) / "real" / "mukca" / "urdf" / "panda.urdf";

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::string without_rpy(const std::string& line) { return std::regex_replace(line, std::regex(" rpy=\"[^\"]*\""), ""); }

Eigen::VectorXd random_offsets(int n, std::mt19937& rng) {
  std::normal_distribution<double> offset(0.0, 0.01);
  Eigen::VectorXd delta(n);
  for (int i = 0; i < n; ++i) delta[i] = offset(rng);
  delta[0] = 0.0;  // held fixed: its joint must stay byte-identical
  return delta;
}

/// Loads the calibrated text back and compares its FK at raw readings with the calibrated model's.
void expect_reproduces_calibrated_model(const RobotModel& model, const std::string& text, const Eigen::VectorXd& delta) {
  const RobotModel back = datasets::read_urdf_robot_text(text, "calibrated.urdf", model.urdf->base_link, model.urdf->tip_link);
  ASSERT_EQ(back.joint_count(), model.joint_count());
  std::mt19937 rng(5);
  double worst_mm = 0, worst_rad = 0;
  for (int k = 0; k < 200; ++k) {
    Eigen::VectorXd q(model.joint_count());
    for (int i = 0; i < q.size(); ++i) {
      const auto& j = model.joints[static_cast<std::size_t>(i)];
      q[i] = std::uniform_real_distribution<double>(j.min_rad, j.max_rad)(rng);
    }
    const Eigen::Isometry3d a = kinematics::flange_pose(back, q), b = kinematics::flange_pose(model, q, delta);
    worst_mm = std::max(worst_mm, (a.translation() - b.translation()).norm());
    worst_rad = std::max(worst_rad, Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle());
  }
  EXPECT_LE(worst_mm, 1e-9) << model.name;
  EXPECT_LE(worst_rad, 1e-12) << model.name;
}

}  // namespace

TEST(CalibratedUrdf, ReproducesTheCalibratedModelAndKeepsEveryOtherByte) {
  std::vector<std::tuple<std::filesystem::path, std::string, std::string>> arms = {
      {kRobots / "irb120.urdf", "base_link", "tool0"},
      {kRobots / "ur5.urdf", "base_link", "tool0"},
      {kRobots / "iiwa14.urdf", "iiwa_link_0", "iiwa_link_ee"}};
  if (std::filesystem::exists(kPanda)) arms.emplace_back(kPanda, "panda_link0", "ball_link");
  std::mt19937 rng(3);
  for (const auto& [file, base, tip] : arms) {
    const RobotModel model = datasets::read_urdf_robot(file, base, tip);
    const Eigen::VectorXd delta = random_offsets(model.joint_count(), rng);
    const std::string input = read_text(file), output = datasets::calibrated_urdf_of(model, delta);
    expect_reproduces_calibrated_model(model, output, delta);
    // Line by line: only the origins of the joints with an offset changed, and only in rpy.
    const auto in_lines = lines_of(input), out_lines = lines_of(output);
    ASSERT_EQ(in_lines.size(), out_lines.size()) << file;
    int changed = 0;
    for (std::size_t k = 0; k < in_lines.size(); ++k) {
      if (in_lines[k] == out_lines[k]) continue;
      ++changed;
      EXPECT_NE(out_lines[k].find("<origin"), std::string::npos) << out_lines[k];
      EXPECT_EQ(without_rpy(in_lines[k]), without_rpy(out_lines[k])) << file;
    }
    EXPECT_EQ(changed, model.joint_count() - 1) << file;  // every joint but the first
  }
}

TEST(CalibratedUrdf, AddsTheOriginOrItsRpyWhereTheJointHasNone) {
  std::string text = read_text(kRobots / "irb120.urdf");
  // joint_1 without <origin>, joint_5 with xyz only, and a commented-out copy of joint_2 that must stay as it is.
  const std::string origin_1 = "<origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n    <parent link=\"base_link\"/>\n    <child link=\"link_1\"/>";
  ASSERT_NE(text.find(origin_1), std::string::npos);
  text.replace(text.find(origin_1), origin_1.size(), "<parent link=\"base_link\"/>\n    <child link=\"link_1\"/>");
  const std::string origin_5 = "<origin xyz=\"0.302 0 0\" rpy=\"0 0 0\"/>";
  text.replace(text.find(origin_5), origin_5.size(), "<origin xyz=\"0.302 0 0\"/>");
  const std::string comment = "<!-- <joint name=\"joint_2\" type=\"revolute\"><origin xyz=\"1 1 1\"/></joint> -->";
  text.insert(text.find("<link name=\"base_link\"/>"), comment + "\n  ");
  const RobotModel model = datasets::read_urdf_robot_text(text, "edited.urdf", "base_link", "tool0");
  Eigen::VectorXd delta(6);
  delta << 0.01, -0.02, 0.003, 0.004, -0.005, 0.006;
  const std::string output = datasets::calibrated_urdf_text(text, "edited.urdf", model, delta);
  EXPECT_NE(output.find(comment), std::string::npos);
  expect_reproduces_calibrated_model(model, output, delta);
}

TEST(CalibratedUrdf, RefusesAModelNotFromAUrdfAndWrongSizes) {
  RobotModel dh;
  dh.joints.resize(1);
  EXPECT_THROW(datasets::calibrated_urdf_of(dh, Eigen::VectorXd::Zero(1)), std::invalid_argument);
  const RobotModel model = datasets::read_urdf_robot(kRobots / "irb120.urdf", "", "tool0");
  EXPECT_THROW(datasets::calibrated_urdf_of(model, Eigen::VectorXd::Zero(5)), std::invalid_argument);
  EXPECT_THROW(datasets::calibrated_urdf_of(model, Eigen::VectorXd::Constant(6, NAN)), std::invalid_argument);
}
