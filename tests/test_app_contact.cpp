// `pointcal import-contacts` and `pointcal calibrate` on a contact dataset,
// through the binary: a simulated Panda session (contact_simulation.hpp)
// written as per-socket CSV files, imported, calibrated; the result.yaml
// offsets checked against the simulator's truth, and bad input named.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "command_runner.hpp"
#include "contact_simulation.hpp"
#include "pointcal/datasets/result_file.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/datasets/urdf_robot.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"

namespace {

namespace fs = std::filesystem;
using pointcal::test::pointcal_binary;
using pointcal::test::run_command;

class ContactCommands : public ::testing::Test {
 protected:
  fs::path dir = fs::temp_directory_path() / ("pointcal_app_contact_" + std::to_string(::getpid()) + "_" +
                                              ::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::string robot_file = POINTCAL_SOURCE_DIR "/data/robots/panda-mdh.yaml";
  void SetUp() override { fs::create_directories(dir); }
  void TearDown() override { fs::remove_all(dir); }
};

TEST_F(ContactCommands, ImportThenCalibrateRecoversTheSimulatedOffsets) {
  const auto robot = pointcal::datasets::load_robot_file(robot_file);
  Eigen::VectorXd q0(7), q1(7);
  q0 << 0.2, -0.3, 0.1, -2.3, 0.1, 1.8, 0.4;
  q1 << -0.6, 0.2, -0.3, -1.9, 0.3, 2.2, -0.5;
  const auto sim = pointcal::test::simulate_contacts(robot, Eigen::Vector3d::Zero(), 3e-5, 0.03, 0.05, {q0, q1}, 11,
                                                     {2, 30, 50.0, 0.3, 2e-3, 2.0});
  for (const auto& record : sim.problem.records) {
    const std::string& socket = sim.problem.socket_names[record.socket];  // "p<placement>.<k>"
    const fs::path folder = dir / "recordings" / socket.substr(0, socket.find('.'));
    fs::create_directories(folder);
    std::ofstream csv(folder / ("hole_" + socket.substr(socket.find('.') + 1) + ".csv"), std::ios::app);
    csv.precision(17);
    for (Eigen::Index i = 0; i < record.joints_q_rad.size(); ++i) csv << (i ? "," : "") << record.joints_q_rad[i];
    csv << "\n";
  }
  const auto imported = run_command(pointcal_binary(), {"import-contacts", (dir / "recordings").string(), "--robot",
                                                        robot_file, "--out", (dir / "dataset").string(),
                                                        "--tool-tolerance-mm", "5", "--socket-distance-mm", "50",
                                                        "--joint-noise", "3e-5", "--contact-noise-mm", "0.03"});
  ASSERT_TRUE(imported.exited && imported.status == 0) << imported.err;
  EXPECT_NE(imported.out.find("imported 120 postures, 4 sockets, 2 distances"), std::string::npos) << imported.out;
  const auto calibrated = run_command(pointcal_binary(), {"calibrate", (dir / "dataset").string(), "--model", "offsets",
                                                          "--out", (dir / "cal").string()});
  ASSERT_TRUE(calibrated.exited && calibrated.status == 0) << calibrated.err << calibrated.out;
  EXPECT_NE(calibrated.out.find("p0.0"), std::string::npos) << calibrated.out;
  EXPECT_NE(calibrated.out.find("distance p0.0 - p0.1"), std::string::npos) << calibrated.out;
  const auto result = pointcal::datasets::read_result_file(dir / "cal" / "result.yaml");
  EXPECT_EQ(result.method, "offsets");
  EXPECT_FALSE(result.identifiable[0]);
  EXPECT_FALSE(result.identifiable[6]);
  for (int i = 1; i < 6; ++i) {
    ASSERT_TRUE(result.joint_offsets_sigma_rad[i]);
    EXPECT_LT(std::abs(result.joint_offsets_rad[i] - sim.truth.offsets_rad[i]), 4.0 * *result.joint_offsets_sigma_rad[i])
        << "delta_" << i + 1;
  }
  ASSERT_TRUE(result.extra.count("tool_point"));
  ASSERT_TRUE(result.extra.count("sockets"));
  EXPECT_EQ(result.extra.at("sockets").size(), 4u);
  EXPECT_EQ(result.status, "accepted");
}

// `--model full` through the binary: result.yaml lists every origin error,
// calibrated.urdf (a generated one for this MDH robot) is the fitted model,
// and `export` refuses the joint-offset formats for it.
TEST_F(ContactCommands, ModelFullWritesItsLinkErrorsAndACalibratedUrdf) {
  const auto robot = pointcal::datasets::load_robot_file(robot_file);
  Eigen::VectorXd q0(7), q1(7);
  q0 << 0.2, -0.3, 0.1, -2.3, 0.1, 1.8, 0.4;
  q1 << -0.6, 0.2, -0.3, -1.9, 0.3, 2.2, -0.5;
  const auto sim = pointcal::test::simulate_contacts(robot, Eigen::Vector3d::Zero(), 3e-5, 0.03, 0.05, {q0, q1}, 12,
                                                     {3, 30, 50.0, 0.3, 2e-3, 2.0});
  for (const auto& record : sim.problem.records) {
    const std::string& socket = sim.problem.socket_names[record.socket];
    const fs::path folder = dir / "recordings" / socket.substr(0, socket.find('.'));
    fs::create_directories(folder);
    std::ofstream csv(folder / ("hole_" + socket.substr(socket.find('.') + 1) + ".csv"), std::ios::app);
    csv.precision(17);
    for (Eigen::Index i = 0; i < record.joints_q_rad.size(); ++i) csv << (i ? "," : "") << record.joints_q_rad[i];
    csv << "\n";
  }
  ASSERT_EQ(run_command(pointcal_binary(), {"import-contacts", (dir / "recordings").string(), "--robot", robot_file,
                                            "--out", (dir / "dataset").string(), "--tool-tolerance-mm", "5",
                                            "--socket-distance-mm", "50", "--joint-noise", "3e-5",
                                            "--contact-noise-mm", "0.03"}).status, 0);
  const auto calibrated = run_command(pointcal_binary(), {"calibrate", (dir / "dataset").string(), "--model", "full",
                                                          "--out", (dir / "cal").string()});
  ASSERT_TRUE(calibrated.exited && calibrated.status == 0) << calibrated.err << calibrated.out;
  EXPECT_NE(calibrated.out.find("--model full"), std::string::npos) << calibrated.out;
  EXPECT_NE(calibrated.out.find("origin_2."), std::string::npos) << calibrated.out;
  const auto result = pointcal::datasets::read_result_file(dir / "cal" / "result.yaml");
  EXPECT_EQ(result.method, "full");
  ASSERT_TRUE(result.extra.count("link_parameters"));
  EXPECT_EQ(result.extra.at("link_parameters").size(), 35u);
  for (int i = 1; i < 6; ++i)  // the arm as drawn: offsets alone are the truth, the link errors ~0
    EXPECT_LT(std::abs(result.joint_offsets_rad[i] - sim.truth.offsets_rad[i]), 4.0 * *result.joint_offsets_sigma_rad[i]);
  // calibrated.urdf read back by pointcal's URDF reader gives the fitted balls.
  ASSERT_TRUE(fs::exists(dir / "cal" / "calibrated.urdf"));
  const auto back = pointcal::datasets::read_urdf_robot(dir / "cal" / "calibrated.urdf", "base", "flange");
  const auto& sockets = result.extra.at("sockets");
  std::vector<double> sum2(sim.problem.socket_names.size(), 0.0);
  std::vector<int> count(sim.problem.socket_names.size(), 0);
  for (const auto& record : sim.problem.records) {
    const Eigen::Vector3d ball = pointcal::kinematics::flange_pose(back, record.joints_q_rad).translation();
    const YAML::Node s = sockets[static_cast<std::size_t>(record.socket)]["position"];
    const Eigen::Vector3d socket(s[0].as<double>(), s[1].as<double>(), s[2].as<double>());
    sum2[record.socket] += (ball - socket).squaredNorm();
    ++count[record.socket];
  }
  for (std::size_t k = 0; k < sum2.size(); ++k)  // the solver's own RMS of |ball - socket|, per socket
    EXPECT_NEAR(std::sqrt(sum2[k] / count[k]), sockets[k]["rms_residual_mm"].as<double>(), 1e-6) << "socket " << k;
  const auto exported = run_command(pointcal_binary(), {"export", (dir / "cal").string(), "--format", "ur", "--out",
                                                        (dir / "ur.yaml").string()});
  EXPECT_NE(exported.status, 0);
  EXPECT_NE(exported.err.find("calibrated.urdf"), std::string::npos) << exported.err;
  EXPECT_FALSE(fs::exists(dir / "ur.yaml"));
}

TEST_F(ContactCommands, AMalformedRowIsOneLineNamingFileAndLine) {
  fs::create_directories(dir / "recordings" / "a");
  std::ofstream(dir / "recordings" / "a" / "hole_0.csv") << "0,0,0,-1,0,1,0\n0,0,0,-1,0,1\n";
  const auto outcome = run_command(pointcal_binary(), {"import-contacts", (dir / "recordings").string(), "--robot",
                                                       robot_file, "--out", (dir / "dataset").string()});
  ASSERT_TRUE(outcome.exited);
  EXPECT_NE(outcome.status, 0);
  EXPECT_EQ(outcome.error_lines(), 1) << outcome.err;
  EXPECT_NE(outcome.err.find("hole_0.csv: line 2: expected 7 comma-separated joint readings, got 6"), std::string::npos)
      << outcome.err;
  EXPECT_FALSE(fs::exists(dir / "dataset" / "dataset.yaml"));
}

}  // namespace
