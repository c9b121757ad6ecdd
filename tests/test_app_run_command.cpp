// `pointcal run --cell FILE` end to end: the built binary against simulated
// peers served from this process over loopback (the TCP robot protocol and
// the PSD box over UDP, both on one simulated world), the camera a folder
// holding the view the world's camera renders from the cell's view joints.
// Judged by the peers' own counters and the dataset on disk, never by the
// command's own report alone.
#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <yaml-cpp/yaml.h>

#include "command_runner.hpp"
#include "drivers_peers.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/drivers/peers/psd_box_server.hpp"
#include "pointcal/drivers/peers/tcp_robot_server.hpp"
#include "pointcal/drivers/socket.hpp"

namespace fs = std::filesystem;
using namespace pointcal;

namespace {

const std::string kScenario = POINTCAL_SOURCE_DIR "/data/scenarios/irb120-dual-psd.yaml";

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("pointcal-run-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string text_of(const fs::path& path) {
  std::stringstream s;
  s << std::ifstream(path).rdbuf();
  return s.str();
}

std::vector<std::string> lines_of(const fs::path& path) {
  std::vector<std::string> out;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

/// Exit status of `pointcal ARGS` (words separated by spaces; -1 when killed
/// by a signal), stdout and stderr into dir/out.txt and dir/err.txt.
int run_pointcal(const std::string& args, const fs::path& dir) {
  std::vector<std::string> words;
  std::istringstream in(args);
  for (std::string w; in >> w;) words.push_back(w);
  const test::CommandOutcome r = test::run_pointcal(words, 120.0);
  std::ofstream(dir / "out.txt") << r.out;
  std::ofstream(dir / "err.txt") << r.err;
  return r.exited ? r.status : -1;
}

/// A TCP port on loopback that nothing listens on (bound, then released).
int closed_port() {
  drivers::TcpListener probe({"127.0.0.1", 0}, "probe");
  return probe.local_endpoint().port;
}

/// One simulated cell behind its network peers, and a cell file pointing at them.
struct LoopbackCell {
  sim::Scenario scenario = test::default_scenario();
  std::unique_ptr<sim::World> world = sim::make_world(scenario);
  std::mutex mutex;
  std::unique_ptr<drivers::peers::TcpRobotServer> robot;
  std::unique_ptr<drivers::peers::PsdBoxServer> box;
  fs::path dir;

  explicit LoopbackCell(const std::string& name) : dir(scratch(name)) {
    // The camera's folder: the view from the first view joints, laser off.
    world->laser().set_on(false);
    world->arm().move_to(scenario.session.view_joints.at(0));
    fs::create_directories(dir / "camera");
    if (!cv::imwrite((dir / "camera" / "view.png").string(), world->camera().grab()))
      throw std::runtime_error("could not write the camera's view");
    drivers::peers::TcpRobotServerOptions ro;
    ro.arm_mutex = &mutex;
    robot = std::make_unique<drivers::peers::TcpRobotServer>(world->arm(), nullptr, ro);
    drivers::peers::PsdBoxServerOptions bo;
    bo.rate_hz = 500;
    bo.device_mutex = &mutex;
    box = std::make_unique<drivers::peers::PsdBoxServer>(world->psds(), &world->laser(), bo);
  }

  /// Writes the cell file; the model sections come from the scenario file
  /// (each holds its section at the top level), the poses from `plan`.
  fs::path write_cell(const std::string& plan, int robot_port = -1, double robot_timeout_s = 2.0) const {
    const auto& q = scenario.session.view_joints.at(0);
    std::ostringstream view;
    view.precision(17);
    for (Eigen::Index i = 0; i < q.size(); ++i) view << (i ? ", " : "") << q[i];
    const fs::path file = dir / "cell.yaml";
    std::ofstream out(file);
    out << "format: pointcal-cell\nversion: 1\n"
        << "robot: " << kScenario << "\nlaser: " << kScenario << "\ncamera: " << kScenario
        << "\nfixture: " << kScenario << "\n"
        << "noise: {joint_rad: 1.0e-5, psd_mm: 0.002}\n"
        << "session:\n  view_joints: [[" << view.str() << "]]\n  poses_per_target: " << plan << "\n"
        << "drivers:\n"
        << "  robot: {driver: tcp, address: 127.0.0.1:" << (robot_port >= 0 ? robot_port : robot->local_endpoint().port)
        << ", timeout_s: " << robot_timeout_s << ", move_timeout_s: 10}\n"
        << "  psd_box: {transport: udp, address: 127.0.0.1:" << box->local_endpoint().port
        << ", listen: 127.0.0.1:0, timeout_s: 1.0}\n"
        << "  camera: {driver: folder, path: " << (dir / "camera").string() << ", loop: true}\n"
        << "  laser: {driver: psd-box}\n";
    return file;
  }
};

/// The command's failure: a non-zero status and, last on stderr (after the
/// progress lines), one line "pointcal: error: ..." holding each fragment.
void expect_one_error_line(int status, const fs::path& dir, const std::vector<std::string>& fragments) {
  EXPECT_NE(status, 0);
  const auto lines = lines_of(dir / "err.txt");
  ASSERT_FALSE(lines.empty()) << "nothing on stderr";
  const std::string& last = lines.back();
  EXPECT_EQ(last.rfind("pointcal: error: ", 0), 0u) << last;
  for (const auto& f : fragments) EXPECT_NE(last.find(f), std::string::npos) << "'" << f << "' not in: " << last;
  int error_lines = 0;
  for (const auto& l : lines) error_lines += l.rfind("pointcal: error", 0) == 0;
  EXPECT_EQ(error_lines, 1) << text_of(dir / "err.txt");
}

TEST(RunCommand, SessionOverLoopbackWritesAValidDatasetOfAlignedRecords) {
  LoopbackCell cell("session");
  const fs::path file = cell.write_cell("{A: 2, B: 0, P: 3}");
  const fs::path out = cell.dir / "dataset";
  const int status = run_pointcal("run --cell " + file.string() + " --out " + out.string(), cell.dir);
  ASSERT_EQ(status, 0) << text_of(cell.dir / "err.txt");
  // Moves happened on the peer's arm, and the dataset reads back and validates.
  EXPECT_GT(cell.robot->moves(), 0);
  const datasets::Dataset d = datasets::read_dataset(out);
  EXPECT_NO_THROW(datasets::validate_dataset(d, out / "dataset.yaml"));
  ASSERT_GE(d.records.size(), 1u) << text_of(cell.dir / "out.txt");
  EXPECT_EQ(d.robot.joint_count(), cell.scenario.robot.joint_count());
  for (const auto& r : d.records) {
    // Aligned means the chain's PSDs read near their centres: within the
    // session's default fine tolerance plus the PSD noise, far inside the
    // 5 mm half-width of the active area.
    ASSERT_FALSE(r.psd.empty()) << "record " << r.id;
    for (const auto& [id, reading] : r.psd) {
      EXPECT_LT(std::abs(reading.x_mm), 0.05) << "record " << r.id << " " << id;
      EXPECT_LT(std::abs(reading.y_mm), 0.05) << "record " << r.id << " " << id;
    }
    EXPECT_EQ(r.joints.size(), cell.scenario.robot.joint_count());
  }
  const std::string summary = text_of(cell.dir / "out.txt");
  EXPECT_NE(summary.find("aligned " + std::to_string(d.records.size()) + " of 5 poses"), std::string::npos) << summary;
}

TEST(RunCommand, DryRunPrintsWhatItSeesAndMovesNothing) {
  LoopbackCell cell("dry");
  const fs::path file = cell.write_cell("{A: 1}");
  const Eigen::VectorXd q_before = cell.world->arm().read_joints();
  const int status = run_pointcal("run --cell " + file.string() + " --dry-run", cell.dir);
  ASSERT_EQ(status, 0) << text_of(cell.dir / "err.txt");
  EXPECT_EQ(cell.robot->moves(), 0);
  const YAML::Node printed = YAML::LoadFile((cell.dir / "out.txt").string());
  EXPECT_EQ(printed["moved"].as<bool>(), false);
  EXPECT_EQ(printed["robot"]["driver"].as<std::string>(), "tcp");
  const auto joints = printed["robot"]["joints"].as<std::vector<double>>();
  ASSERT_EQ(static_cast<Eigen::Index>(joints.size()), q_before.size());
  for (Eigen::Index i = 0; i < q_before.size(); ++i) EXPECT_NEAR(joints[static_cast<std::size_t>(i)], q_before[i], 1e-12);  // round-trip decimal text
  EXPECT_EQ(printed["camera"]["width"].as<int>(), cell.scenario.camera.width_px);
  EXPECT_EQ(printed["camera"]["height"].as<int>(), cell.scenario.camera.height_px);
  ASSERT_TRUE(printed["psds"]["PSD1"]) << text_of(cell.dir / "out.txt");
  ASSERT_TRUE(printed["psds"]["PSD2"]);
  EXPECT_FALSE(fs::exists(cell.dir / "dataset"));
}

TEST(RunCommand, ConnectionRefusedIsOneLineAndWritesNothing) {
  LoopbackCell cell("refused");
  const int port = closed_port();
  const fs::path file = cell.write_cell("{A: 1}", port);
  const fs::path out = cell.dir / "dataset";
  const int status = run_pointcal("run --cell " + file.string() + " --out " + out.string(), cell.dir);
  expect_one_error_line(status, cell.dir, {"TCP robot 127.0.0.1:" + std::to_string(port), "connection"});
  EXPECT_FALSE(fs::exists(out / "dataset.yaml"));
}

TEST(RunCommand, ControllerNotReadyStopsBeforeAnyMoveAndKeepsTheEmptyDataset) {
  LoopbackCell cell("not-ready");
  cell.robot->set_ready(false, "teach pendant in manual mode");
  const fs::path file = cell.write_cell("{A: 1}");
  const fs::path out = cell.dir / "dataset";
  const int status = run_pointcal("run --cell " + file.string() + " --out " + out.string(), cell.dir);
  expect_one_error_line(status, cell.dir, {"TCP robot", "wrong mode", "0 records kept"});
  EXPECT_EQ(cell.robot->moves(), 0);
  const datasets::Dataset kept = datasets::read_dataset(out);
  EXPECT_TRUE(kept.records.empty());
}

TEST(RunCommand, TimeoutMidSessionKeepsTheRecordsAlreadyOnDisk) {
  LoopbackCell cell("timeout");
  const fs::path file = cell.write_cell("{A: 0, B: 0, P: 6}", -1, 0.5);
  const fs::path out = cell.dir / "dataset";
  // Once the first record is on disk the robot's bridge stops answering.
  std::atomic<bool> done{false};
  std::atomic<int> records_at_stall{-1};
  std::thread watcher([&] {
    while (!done) {
      try {
        if (fs::exists(out / "dataset.yaml")) {
          const auto n = datasets::read_dataset(out).records.size();
          if (n >= 1) {
            cell.robot->set_stalled(true);
            records_at_stall = static_cast<int>(n);
            return;
          }
        }
      } catch (const std::exception&) {
        // read between the writer's steps: try again
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
  const int status = run_pointcal("run --cell " + file.string() + " --out " + out.string(), cell.dir);
  done = true;
  watcher.join();
  ASSERT_GE(records_at_stall.load(), 1) << "no record before the end of the session: " << text_of(cell.dir / "out.txt");
  expect_one_error_line(status, cell.dir, {"TCP robot", "timeout", "records kept in"});
  const datasets::Dataset kept = datasets::read_dataset(out);
  EXPECT_NO_THROW(datasets::validate_dataset(kept, out / "dataset.yaml"));
  // What was on disk when the link stalled is still there (a pose in progress may have finished first).
  EXPECT_GE(static_cast<int>(kept.records.size()), records_at_stall.load());
  EXPECT_LT(kept.records.size(), 6u);
}

}  // namespace
