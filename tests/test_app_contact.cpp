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

// The simulated session as the recordings' files: <placement>/hole_<k>.csv, one posture a row.
void write_recordings(const pointcal::test::SimulatedContacts& sim, const fs::path& root) {
  for (const auto& record : sim.problem.records) {
    const std::string& socket = sim.problem.socket_names[record.socket];  // "p<placement>.<k>"
    const fs::path folder = root / socket.substr(0, socket.find('.'));
    fs::create_directories(folder);
    std::ofstream csv(folder / ("hole_" + socket.substr(socket.find('.') + 1) + ".csv"), std::ios::app);
    csv.precision(17);
    for (Eigen::Index i = 0; i < record.joints_q_rad.size(); ++i) csv << (i ? "," : "") << record.joints_q_rad[i];
    csv << "\n";
  }
}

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
  write_recordings(sim, dir / "recordings");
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

// `--model full` through the binary: on an arm whose joint origins are off,
// result.yaml lists every origin error and the held-out comparison,
// calibrated.urdf (a generated one for this MDH robot) is the fitted model,
// and `export` refuses the joint-offset formats for it. On the same arm as
// drawn the full model predicts held-out placements no better than the
// offsets and is rejected (exit 3, no calibrated.urdf).
TEST_F(ContactCommands, ModelFullWritesItsLinkErrorsAndACalibratedUrdf) {
  const auto robot = pointcal::datasets::load_robot_file(robot_file);
  Eigen::VectorXd q0(7), q1(7);
  q0 << 0.2, -0.3, 0.1, -2.3, 0.1, 1.8, 0.4;
  q1 << -0.6, 0.2, -0.3, -1.9, 0.3, 2.2, -0.5;
  std::vector<Eigen::Isometry3d> E(7, Eigen::Isometry3d::Identity());
  E[2].translation() = Eigen::Vector3d(0.8, 0.0, -0.5);
  E[4].linear() = Eigen::AngleAxisd(3e-3, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const auto off = pointcal::kinematics::with_origin_corrections(robot, E);
  for (const bool as_drawn : {false, true}) {
    const fs::path run = dir / (as_drawn ? "as_drawn" : "off");
    const auto sim = pointcal::test::simulate_contacts(as_drawn ? robot : off, Eigen::Vector3d::Zero(), 3e-5, 0.03, 0.05,
                                                       {q0, q1}, 12, {3, 30, 50.0, 0.3, 2e-3, 2.0});
    write_recordings(sim, run / "recordings");
    ASSERT_EQ(run_command(pointcal_binary(), {"import-contacts", (run / "recordings").string(), "--robot", robot_file,
                                              "--out", (run / "dataset").string(), "--tool-tolerance-mm", "5",
                                              "--socket-distance-mm", "50", "--joint-noise", "3e-5",
                                              "--contact-noise-mm", "0.03"}).status, 0);
    const auto calibrated = run_command(pointcal_binary(), {"calibrate", (run / "dataset").string(), "--model", "full",
                                                            "--out", (run / "cal").string()});
    ASSERT_TRUE(calibrated.exited) << calibrated.err;
    const auto result = pointcal::datasets::read_result_file(run / "cal" / "result.yaml");
    ASSERT_TRUE(result.extra.count("held_out_comparison"));
    const double full_mm = result.extra.at("held_out_comparison")["full_mm"].as<double>();
    const double offsets_mm = result.extra.at("held_out_comparison")["offsets_mm"].as<double>();
    EXPECT_EQ(result.extra.at("held_out_comparison")["scheme"].as<std::string>(), "placements");
    if (as_drawn) {
      EXPECT_EQ(calibrated.status, 3) << calibrated.out;
      EXPECT_GT(full_mm, offsets_mm);
      EXPECT_NE(calibrated.err.find("use --model offsets"), std::string::npos) << calibrated.err;
      EXPECT_EQ(result.status, "rejected");
      EXPECT_FALSE(fs::exists(run / "cal" / "calibrated.urdf"));
      continue;
    }
    ASSERT_EQ(calibrated.status, 0) << calibrated.err << calibrated.out;
    EXPECT_LT(full_mm, 0.5 * offsets_mm);
    EXPECT_NE(calibrated.out.find("--model full"), std::string::npos) << calibrated.out;
    EXPECT_NE(calibrated.out.find("origin_2."), std::string::npos) << calibrated.out;
    EXPECT_EQ(result.method, "full");
    ASSERT_TRUE(result.extra.count("link_parameters"));
    EXPECT_EQ(result.extra.at("link_parameters").size(), 35u);
    EXPECT_TRUE(fs::exists(run / "cal" / "report.md") && fs::exists(run / "cal" / "report.html"));
    // calibrated.urdf read back by pointcal's URDF reader: per socket the
    // solver's own RMS of |ball - socket|.
    ASSERT_TRUE(fs::exists(run / "cal" / "calibrated.urdf"));
    const auto back = pointcal::datasets::read_urdf_robot(run / "cal" / "calibrated.urdf", "base", "flange");
    const auto& sockets = result.extra.at("sockets");
    std::vector<double> sum2(sim.problem.socket_names.size(), 0.0);
    std::vector<int> count(sim.problem.socket_names.size(), 0);
    for (const auto& record : sim.problem.records) {
      const Eigen::Vector3d ball = pointcal::kinematics::flange_pose(back, record.joints_q_rad).translation();
      const YAML::Node s = sockets[static_cast<std::size_t>(record.socket)]["position"];
      sum2[record.socket] += (ball - Eigen::Vector3d(s[0].as<double>(), s[1].as<double>(), s[2].as<double>())).squaredNorm();
      ++count[record.socket];
    }
    for (std::size_t k = 0; k < sum2.size(); ++k)
      EXPECT_NEAR(std::sqrt(sum2[k] / count[k]), sockets[k]["rms_residual_mm"].as<double>(), 1e-6) << "socket " << k;
    const auto exported = run_command(pointcal_binary(), {"export", (run / "cal").string(), "--format", "ur", "--out",
                                                          (run / "ur.yaml").string()});
    EXPECT_NE(exported.status, 0);
    EXPECT_NE(exported.err.find("calibrated.urdf"), std::string::npos) << exported.err;
    EXPECT_FALSE(fs::exists(run / "ur.yaml"));
  }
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
