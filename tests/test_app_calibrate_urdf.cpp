// `pointcal calibrate` (run_calibration_job) on a dataset whose robot is a
// URDF: calibrated.urdf is written beside result.yaml, and read back its FK
// at raw readings is the calibrated model's (FK at readings + the result's
// offsets) to 1e-9 mm and 1e-12 rad.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "pointcal/app/calibration_job.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/result_file.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/datasets/urdf_robot.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/solver/link_errors.hpp"
#include "aligned_poses.hpp"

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

namespace {

// A PSD dataset of the IRB 120 (its URDF form) whose joint origins are off:
// records aligned on the TRUE arm (tests/support/aligned_poses.hpp), every
// origin error drawn (0.3 mm, 1 mrad), 90 poses over the V fixture.
datasets::Dataset dataset_with_origin_errors(bool urdf_robot) {
  std::mt19937 rng(71);
  std::normal_distribution<double> unit(0.0, 1.0);
  const RobotModel nominal = test::irb120();
  const auto axes = solver::link_tilt_axes(nominal);
  std::vector<Eigen::Isometry3d> E;
  for (const auto& a : axes) {
    const double v[5] = {0.3 * unit(rng), 0.3 * unit(rng), 0.3 * unit(rng), 1e-3 * unit(rng), 1e-3 * unit(rng)};
    E.push_back(solver::origin_correction(v, a));
  }
  test::TrueWorld world = test::default_world(72);
  world.robot = kinematics::with_origin_corrections(nominal, E);
  const test::GeneratorNoise noise;
  datasets::Dataset d;
  d.robot = datasets::load_robot_file(kRobots / (urdf_robot ? "irb120-urdf.yaml" : "irb120.yaml"));
  d.laser = test::default_laser();
  d.fixture = test::dual_psd_fixture();
  d.noise = records::HardwareNoise{noise.joint_rad, noise.psd_mm};
  d.records = test::aligned_records(world, test::random_pose_specs(world.fixture, {30, 30, 30}, 73), noise, 74);
  d.T_base_fixture_estimate = world.T_base_fixture;
  return d;
}

// `--model full` on PSD data: result.yaml lists every joint origin error,
// the held-out comparison with --model offsets accepts it, and calibrated.urdf
// carries the origin errors: read back, its FK at raw readings is the
// calibrated model's (the general chain with the origin errors, at readings +
// offsets). For a URDF robot the input URDF edited; for a DH table the
// generated URDF of the calibrated chain (links base ... flange).
void expect_full_model_calibrated_urdf(bool urdf_robot) {
  const auto dir = std::filesystem::temp_directory_path() /
                   (std::string("pointcal_test_calibrated_urdf_full_") + (urdf_robot ? "urdf" : "dh"));
  std::filesystem::remove_all(dir);
  datasets::write_dataset(dir / "dataset", dataset_with_origin_errors(urdf_robot));
  app::CalibrationJobOptions options;
  options.tool_accuracy = false;
  options.solver.full_model = true;
  const app::CalibrationJob job = app::run_calibration_job(dir / "dataset", dir / "out", options);
  const datasets::ResultFile file = datasets::read_result_file(dir / "out" / "result.yaml");
  ASSERT_TRUE(file.extra.count("link_parameters"));
  EXPECT_EQ(file.extra.at("link_parameters").size(), 30u);
  EXPECT_EQ(file.extra.at("model").as<std::string>(), "full");
  ASSERT_TRUE(file.extra.count("held_out_comparison"));
  const double full_mm = file.extra.at("held_out_comparison")["full_mm"].as<double>();
  const double offsets_mm = file.extra.at("held_out_comparison")["offsets_mm"].as<double>();
  std::printf("%s robot, held out (5 folds): full %.5f mm, offsets %.5f mm\n", urdf_robot ? "URDF" : "DH", full_mm, offsets_mm);
  ASSERT_TRUE(job.accepted()) << job.verdict.rejection;
  EXPECT_LT(full_mm, 0.5 * offsets_mm);
  ASSERT_EQ(job.result.origin_corrections.size(), 6u);
  double largest = 0.0;
  for (const auto& E : job.result.origin_corrections) largest = std::max(largest, E.translation().norm());
  EXPECT_GT(largest, 0.05);  // origin errors were folded in, not only offsets
  const RobotModel calibrated = solver::calibrated_model(job.dataset.robot, job.result);
  const RobotModel back = datasets::read_urdf_robot_text(read_text(dir / "out" / "calibrated.urdf"), "calibrated.urdf",
                                                         urdf_robot ? job.dataset.robot.urdf->base_link : "base",
                                                         urdf_robot ? job.dataset.robot.urdf->tip_link : "flange");
  std::mt19937 rng(6);
  for (int k = 0; k < 100; ++k) {
    Eigen::VectorXd q(6);
    for (int i = 0; i < 6; ++i) q[i] = std::uniform_real_distribution<double>(-2.0, 2.0)(rng);
    const Eigen::Isometry3d a = kinematics::flange_pose(back, q), b = kinematics::flange_pose(calibrated, q, job.result.offsets_rad);
    ASSERT_LE((a.translation() - b.translation()).norm(), 1e-9);
    ASSERT_LE(Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle(), 1e-12);
  }
}

}  // namespace

TEST(CalibrateUrdfRobot, ModelFullFoldsTheOriginErrorsIntoCalibratedUrdf) { expect_full_model_calibrated_urdf(true); }

TEST(CalibrateDhRobot, ModelFullWritesTheCalibratedChainAsUrdf) { expect_full_model_calibrated_urdf(false); }

// Ten records of an arm without origin errors: too few for k folds, so leave
// one out; the full model predicts them worse than the offsets and is
// rejected, and an earlier run's calibrated.urdf does not stay behind.
TEST(CalibrateUrdfRobot, ModelFullThatPredictsWorseThanOffsetsIsRejected) {
  const auto dir = std::filesystem::temp_directory_path() / "pointcal_test_calibrated_urdf_full_rejected";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "out");
  datasets::write_dataset(dir / "dataset", datasets::read_dataset(std::filesystem::path(POINTCAL_SOURCE_DIR) / "datasets" / "samples" / "irb120-dual-psd"));
  std::ofstream(dir / "out" / "calibrated.urdf") << "<robot/>";
  app::CalibrationJobOptions options;
  options.tool_accuracy = false;
  options.solver.full_model = true;
  const app::CalibrationJob job = app::run_calibration_job(dir / "dataset", dir / "out", options);
  ASSERT_TRUE(job.validation.has_value());
  EXPECT_EQ(job.validation->folds, static_cast<int>(job.dataset.records.size()));
  ASSERT_TRUE(job.offsets_held_out_rms_mm.has_value());
  std::printf("held out (leave one out): full %.5f mm, offsets %.5f mm\n", *job.validation->held_out_rms_mm,
              *job.offsets_held_out_rms_mm);
  EXPECT_GT(*job.validation->held_out_rms_mm, *job.offsets_held_out_rms_mm);
  EXPECT_FALSE(job.accepted());
  EXPECT_NE(job.verdict.rejection.find("--model offsets"), std::string::npos) << job.verdict.rejection;
  EXPECT_FALSE(std::filesystem::exists(dir / "out" / "calibrated.urdf"));
}
