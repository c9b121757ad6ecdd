// Cell files and camera sources: the shipped examples load, bad keys are
// errors naming the key path, a folder camera replays its images in order,
// and a cell opens its drivers against the simulated peers over loopback.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <mutex>

#include <opencv2/imgcodecs.hpp>

#include "drivers_peers.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/drivers/camera_sources.hpp"
#include "pointcal/drivers/cell_file.hpp"
#include "pointcal/drivers/driver_error.hpp"
#include "pointcal/drivers/peers/psd_box_server.hpp"
#include "pointcal/drivers/peers/tcp_robot_server.hpp"

namespace pointcal::drivers {
namespace {

namespace fs = std::filesystem;
const fs::path kSource = POINTCAL_SOURCE_DIR;

fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("pointcal_test_drivers_cell_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

vision::CameraModel small_camera(int w, int h) {
  vision::CameraModel c;
  c.width_px = w;
  c.height_px = h;
  c.fx_px = c.fy_px = 100;
  c.cx_px = (w - 1) / 2.0;
  c.cy_px = (h - 1) / 2.0;
  return c;
}

TEST(CellFile, ShippedExamplesLoad) {
  const CellConfig egm = load_cell_file(kSource / "data/cells/irb120-egm.yaml");
  EXPECT_EQ(egm.robot_driver, RobotDriver::egm);
  EXPECT_EQ(egm.egm.local.port, 6510);
  EXPECT_EQ(egm.model.robot.joint_count(), 6);
  EXPECT_EQ(egm.model.fixture.psds.size(), 2u);
  EXPECT_EQ(egm.camera_driver, CameraDriver::v4l2);
  EXPECT_EQ(egm.video.device_index.value(), 0);
  EXPECT_EQ(egm.laser_driver, LaserDriver::psd_box);
  const CellConfig tcp = load_cell_file(kSource / "data/cells/tcp-robot.yaml");
  EXPECT_EQ(tcp.robot_driver, RobotDriver::tcp);
  EXPECT_EQ(tcp.tcp.server.to_string(), "192.168.1.10:7000");
  EXPECT_EQ(tcp.psd_box.transport, Transport::tcp);
  EXPECT_EQ(tcp.camera_driver, CameraDriver::gstreamer);
  EXPECT_EQ(tcp.laser_driver, LaserDriver::robot_tcp);
}

std::string example_with(const std::string& from, const std::string& to) {
  std::ifstream in(kSource / "data/cells/irb120-egm.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
  // Section files relative to the copy's directory: make them absolute.
  for (const std::string key : {"../robots/", "../fixtures/"}) {
    const auto k = text.find(key);
    if (k != std::string::npos) text.replace(k, key.size(), (kSource / "data" / key.substr(3)).string());
  }
  return text;
}

void expect_file_error(const std::string& text, const std::string& key_fragment) {
  const fs::path dir = temp_dir("bad");
  std::ofstream(dir / "cell.yaml") << text;
  try {
    load_cell_file(dir / "cell.yaml");
    ADD_FAILURE() << "no error";
  } catch (const datasets::FileError& e) {
    EXPECT_NE(e.key_path().find(key_fragment), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("cell.yaml"), std::string::npos) << e.what();
  }
}

TEST(CellFile, BadDriversAreErrorsNamingTheKey) {
  expect_file_error(example_with("driver: egm", "driver: kuka"), "drivers.robot.driver");
  expect_file_error(example_with("listen: 0.0.0.0:6510", "listen: 0.0.0.0"), "drivers.robot.listen");
  expect_file_error(example_with("transport: udp", "transport: serial"), "drivers.psd_box.transport");
  expect_file_error(example_with("settle_s: 0.2", "settle_s: -1"), "drivers.robot.settle_s");
  expect_file_error(example_with("driver: psd-box", "driver: robot-tcp"), "drivers.laser.driver");
  expect_file_error(example_with("[[0.0331901, 0.0836024, 0.497384, 0.148173, 0.603374, -1.89326]]", "[[0.25, 0.35]]"), "session.view_joints");
  // The session keys a scenario takes, read by the same reader.
  expect_file_error(example_with("distance_range_mm: [100, 400]", "distance_range_mm: [400, 100]"), "session.distance_range_mm");
  expect_file_error(example_with("cone_range_rad: [0.15, 0.6]", "cone_range_rad: [0.15, 1.6]"), "session.cone_range_rad");
  expect_file_error(example_with("cone_range_rad: [0.15, 0.6]", "cone_range_rad: [0.15, 0.6]\n  fine_tolerance_mm: -1"),
                    "session.fine_tolerance_mm");
  expect_file_error(example_with("cone_range_rad: [0.15, 0.6]", "cone_range_rad: [0.15, 0.6]\n  planner: best"), "session.planner");
  expect_file_error(example_with("cone_range_rad: [0.15, 0.6]", "cone_range_rad: [0.15, 0.6]\n  model: links"), "session.model");
}

TEST(FolderCamera, ReplaysImagesInNameOrderAsGreyOfTheModelsSize) {
  const fs::path dir = temp_dir("folder");
  for (int k : {2, 0, 1}) {
    cv::Mat colour(30, 40, CV_8UC3, cv::Scalar(10 * k, 10 * k, 10 * k));
    cv::imwrite((dir / ("f" + std::to_string(k) + ".png")).string(), colour);
  }
  std::ofstream(dir / "notes.txt") << "not an image";
  FolderCamera camera(dir, small_camera(40, 30));
  ASSERT_EQ(camera.files().size(), 3u);
  for (int k = 0; k < 3; ++k) {
    const cv::Mat frame = camera.grab();
    EXPECT_EQ(frame.type(), CV_8UC1);
    EXPECT_EQ(frame.at<std::uint8_t>(5, 5), 10 * k);
  }
  EXPECT_THROW(camera.grab(), DriverError);  // all replayed
  FolderCamera wrong(dir, small_camera(64, 48));
  try {
    wrong.grab();
    FAIL();
  } catch (const DriverError& e) {
    EXPECT_EQ(e.kind(), DriverErrorKind::protocol);
    EXPECT_NE(std::string(e.what()).find("40 x 30 px, the camera model says 64 x 48"), std::string::npos) << e.what();
  }
  EXPECT_THROW(FolderCamera(dir / "missing", small_camera(40, 30)), DriverError);
}

TEST(VideoCamera, OpensAnImageSequenceThroughVideoCaptureAndRefusesAMissingDevice) {
  // VideoCapture's image-sequence backend: the same code path as a URL or pipeline, no hardware needed.
  const fs::path dir = temp_dir("video");
  for (int k = 0; k < 4; ++k) {
    cv::imwrite((dir / cv::format("img_%03d.png", k)).string(), cv::Mat(30, 40, CV_8UC1, cv::Scalar(50 + k)));
  }
  VideoCameraOptions o;
  o.pipeline = (dir / "img_%03d.png").string();
  o.discard_frames = 0;
  VideoCamera camera(o, small_camera(40, 30));
  EXPECT_EQ(camera.grab().at<std::uint8_t>(0, 0), 50);
  EXPECT_EQ(camera.grab().at<std::uint8_t>(0, 0), 51);
  VideoCameraOptions missing;
  missing.device_index = 99;
  EXPECT_THROW(VideoCamera(missing, small_camera(40, 30)), DriverError);
}

TEST(CellFile, OpensItsDriversAgainstTheSimulatedPeers) {
  auto world = test::default_world();
  std::mutex mutex;
  peers::TcpRobotServerOptions ro;
  ro.arm_mutex = &mutex;
  peers::TcpRobotServer robot_server(world->arm(), &world->laser(), ro);
  peers::PsdBoxServerOptions bo;
  bo.transport = Transport::tcp;
  bo.device_mutex = &mutex;
  peers::PsdBoxServer box(world->psds(), nullptr, bo);
  const fs::path dir = temp_dir("open");
  fs::create_directories(dir / "frames");
  cv::imwrite((dir / "frames/a.png").string(), cv::Mat(1024, 1280, CV_8UC1, cv::Scalar(77)));
  std::string text = example_with("driver: egm", "driver: tcp\n    address: " + robot_server.local_endpoint().to_string());
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"transport: udp", "transport: tcp"},
           {"address: 192.168.125.50:7100", "address: " + box.local_endpoint().to_string()},
           {"driver: v4l2", "driver: folder\n    path: frames"},
           {"driver: psd-box", "driver: robot-tcp"}}) {
    text.replace(text.find(from), from.size(), to);
  }
  std::ofstream(dir / "cell.yaml") << text;
  const CellConfig cell = load_cell_file(dir / "cell.yaml");
  CellDevices d = open_cell(cell);
  EXPECT_EQ(d.arm->read_joints(), world->readings());
  EXPECT_EQ(d.psds->read().size(), 2u);
  EXPECT_EQ(d.camera->grab().at<std::uint8_t>(0, 0), 77);
  d.laser->set_on(true);
  EXPECT_TRUE(world->laser().is_on());
}

}  // namespace
}  // namespace pointcal::drivers
