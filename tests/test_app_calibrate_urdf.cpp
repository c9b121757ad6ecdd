// `pointcal calibrate` (run_calibration_job) on a dataset whose robot is a
// URDF: calibrated.urdf is written beside result.yaml, and read back its FK
// at raw readings is the calibrated model's (FK at readings + the result's
// offsets) to 1e-9 mm and 1e-12 rad.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "pointcal/app/calibration_job.hpp"
#include "pointcal/datasets/result_file.hpp"
#include "pointcal/datasets/urdf_robot.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"

using namespace pointcal;
using kinematics::RobotModel;

namespace {

const std::filesystem::path kRobots = std::filesystem::path(POINTCAL_SOURCE_DIR) / "data" / "robots";

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void expect_reproduces_calibrated_model(const RobotModel& model, const std::string& text, const Eigen::VectorXd& delta) {
  const RobotModel back = datasets::read_urdf_robot_text(text, "calibrated.urdf", model.urdf->base_link, model.urdf->tip_link);
  ASSERT_EQ(back.joint_count(), model.joint_count());
  std::mt19937 rng(5);
  for (int k = 0; k < 200; ++k) {
    Eigen::VectorXd q(model.joint_count());
    for (int i = 0; i < q.size(); ++i) {
      const auto& j = model.joints[static_cast<std::size_t>(i)];
      q[i] = std::uniform_real_distribution<double>(j.min_rad, j.max_rad)(rng);
    }
    const Eigen::Isometry3d a = kinematics::flange_pose(back, q), b = kinematics::flange_pose(model, q, delta);
    ASSERT_LE((a.translation() - b.translation()).norm(), 1e-9);
    ASSERT_LE(Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle(), 1e-12);
  }
}

}  // namespace

TEST(CalibrateUrdfRobot, WritesCalibratedUrdfBesideResultYaml) {
  // The sample IRB 120 dataset with its robot section in the URDF form (same FK as its DH table).
  const auto dir = std::filesystem::temp_directory_path() / "pointcal_test_calibrated_urdf";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "dataset");
  std::string text = read_text(std::filesystem::path(POINTCAL_SOURCE_DIR) / "datasets" / "samples" / "irb120-dual-psd" / "dataset.yaml");
  const std::size_t robot = text.find("robot:\n"), laser = text.find("laser:\n");
  ASSERT_TRUE(robot != std::string::npos && laser != std::string::npos);
  text.replace(robot, laser - robot, "robot: {urdf: " + (kRobots / "irb120.urdf").string() + ", tip_link: tool0}\n");
  std::ofstream(dir / "dataset" / "dataset.yaml") << text;
  app::CalibrationJobOptions options;
  options.folds = 0;
  options.tool_accuracy = false;
  const app::CalibrationJob job = app::run_calibration_job(dir / "dataset", dir / "out", options);
  ASSERT_TRUE(std::filesystem::exists(dir / "out" / "calibrated.urdf"));
  ASSERT_TRUE(std::filesystem::exists(dir / "out" / "result.yaml"));
  const Eigen::VectorXd delta = datasets::read_result_file(dir / "out" / "result.yaml").joint_offsets_rad;
  EXPECT_GT(delta.cwiseAbs().maxCoeff(), 1e-4);  // something was folded in
  expect_reproduces_calibrated_model(job.dataset.robot, read_text(dir / "out" / "calibrated.urdf"), delta);
}
