#include "pointcal/drivers/cell_file.hpp"
#include "pointcal/datasets/session_plan.hpp"

#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/datasets/yaml_node.hpp"
#include "pointcal/drivers/driver_error.hpp"

namespace pointcal::drivers {
namespace {

using datasets::YamlNode;

std::filesystem::path relative_to(const std::filesystem::path& file, const std::string& text) {
  const std::filesystem::path p(text);
  return p.is_absolute() ? p : file.parent_path() / p;
}

// A section inline, or a string naming a file that holds it at its top level.
template <typename T, typename Read, typename Load>
T section(const YamlNode& root, const std::string& key, const std::filesystem::path& file, Read read, Load load) {
  const YamlNode node = root[key];
  if (node.is_map()) return read(node);
  const std::string name = node.as_string();
  try {
    return load(relative_to(file, name));
  } catch (const datasets::FileError& e) {
    // Name the cell file and key too: the section file alone does not say who asked for it.
    throw datasets::FileError(node.file(), node.path(), e.what());
  }
}

Endpoint endpoint(const YamlNode& node) {
  try {
    return Endpoint::parse(node.as_string(), node.path());
  } catch (const DriverError&) {
    node.fail("expected host:port, e.g. 192.168.125.1:6510");
  }
}

double positive(const YamlNode& node) {
  const double v = node.as_double();
  if (!(v > 0.0)) node.fail("expected a positive number");
  return v;
}

template <typename Set>
void optional_positive(const YamlNode& map, const std::string& key, Set set) {
  if (auto n = map.optional(key)) set(positive(*n));
}

}  // namespace

CellConfig load_cell_file(const std::filesystem::path& path) {
  const YamlNode root = YamlNode::load_file(path);
  CellConfig cell;
  cell.file = path.string();
  if (root["format"].as_string() != "pointcal-cell") root["format"].fail("expected pointcal-cell");
  if (root["version"].as_int() != 1) root["version"].fail("expected version 1");
  cell.model.robot = section<kinematics::RobotModel>(root, "robot", path, datasets::read_robot, datasets::load_robot_file);
  cell.model.laser = section<kinematics::LaserBeam>(root, "laser", path, datasets::read_laser, datasets::load_laser_file);
  cell.model.camera = section<vision::CameraModel>(root, "camera", path, datasets::read_camera, datasets::load_camera_file);
  cell.model.fixture = section<kinematics::Fixture>(root, "fixture", path, datasets::read_fixture, datasets::load_fixture_file);
  if (auto n = root.optional("noise")) cell.noise = datasets::read_noise(*n);
  try {
    cell.model.validate();
  } catch (const std::invalid_argument& e) {
    root.fail(std::string("the cell's model is unusable: ") + e.what());
  }
  cell.session = datasets::read_session_plan(root["session"], cell.model.robot, cell.model.fixture, /*poses_required=*/false);

  const YamlNode drivers = root["drivers"];
  const YamlNode robot = drivers["robot"];
  const std::string robot_kind = robot["driver"].as_string();
  if (robot_kind == "egm") {
    cell.robot_driver = RobotDriver::egm;
    if (auto n = robot.optional("listen")) cell.egm.local = endpoint(*n);
    optional_positive(robot, "max_speed_rad_s", [&](double v) { cell.egm.max_speed_rad_s = v; });
    optional_positive(robot, "max_move_rad", [&](double v) { cell.egm.max_move_rad = v; });
    optional_positive(robot, "tolerance_rad", [&](double v) { cell.egm.position_tolerance_rad = v; });
    optional_positive(robot, "settle_s", [&](double v) { cell.egm.settle_s = v; });
    optional_positive(robot, "timeout_s", [&](double v) { cell.egm.receive_timeout_s = v; });
    optional_positive(robot, "connect_timeout_s", [&](double v) { cell.egm.connect_timeout_s = v; });
  } else if (robot_kind == "tcp") {
    cell.robot_driver = RobotDriver::tcp;
    cell.tcp.server = endpoint(robot["address"]);
    optional_positive(robot, "timeout_s", [&](double v) { cell.tcp.reply_timeout_s = v; });
    optional_positive(robot, "move_timeout_s", [&](double v) { cell.tcp.move_timeout_s = v; });
    optional_positive(robot, "max_move_rad", [&](double v) { cell.tcp.max_move_rad = v; });
  } else {
    robot["driver"].fail("expected egm or tcp");
  }

  const YamlNode box = drivers["psd_box"];
  const std::string transport = box.optional("transport") ? box["transport"].as_string() : "udp";
  if (transport == "udp") {
    cell.psd_box.transport = Transport::udp;
  } else if (transport == "tcp") {
    cell.psd_box.transport = Transport::tcp;
  } else {
    box["transport"].fail("expected udp or tcp");
  }
  cell.psd_box.box = endpoint(box["address"]);
  if (auto n = box.optional("listen")) cell.psd_box.local = endpoint(*n);
  optional_positive(box, "timeout_s", [&](double v) { cell.psd_box.timeout_s = v; });
  optional_positive(box, "stale_after_s", [&](double v) { cell.psd_box.stale_after_s = v; });

  const YamlNode camera = drivers["camera"];
  const std::string camera_kind = camera["driver"].as_string();
  if (camera_kind == "v4l2") {
    cell.camera_driver = CameraDriver::v4l2;
    const int index = camera["device"].as_int();
    if (index < 0) camera["device"].fail("expected a device index >= 0 (/dev/videoN)");
    cell.video.device_index = index;
  } else if (camera_kind == "gstreamer") {
    cell.camera_driver = CameraDriver::gstreamer;
    cell.video.pipeline = camera["pipeline"].as_string();
  } else if (camera_kind == "folder") {
    cell.camera_driver = CameraDriver::folder;
    cell.camera_folder = relative_to(path, camera["path"].as_string());
    if (auto n = camera.optional("loop")) cell.camera_loop = n->as_bool();
  } else {
    camera["driver"].fail("expected v4l2, gstreamer or folder");
  }
  if (auto n = camera.optional("exposure")) cell.video.exposure = n->as_double();

  const YamlNode laser = drivers["laser"];
  const std::string laser_kind = laser["driver"].as_string();
  if (laser_kind == "robot-tcp") {
    if (cell.robot_driver != RobotDriver::tcp) laser["driver"].fail("robot-tcp needs drivers.robot.driver: tcp");
    cell.laser_driver = LaserDriver::robot_tcp;
  } else if (laser_kind == "psd-box") {
    cell.laser_driver = LaserDriver::psd_box;
  } else {
    laser["driver"].fail("expected robot-tcp or psd-box");
  }
  return cell;
}

CellDevices open_cell(const CellConfig& cell) {
  CellDevices d;
  std::vector<std::pair<double, double>> limits;
  for (const auto& j : cell.model.robot.joints) limits.emplace_back(j.min_rad, j.max_rad);
  TcpRobot* tcp = nullptr;
  if (cell.robot_driver == RobotDriver::egm) {
    auto egm = std::make_unique<EgmRobot>(limits, cell.egm);
    egm->wait_connected();
    d.arm = std::move(egm);
  } else {
    auto robot = std::make_unique<TcpRobot>(cell.tcp, limits);
    tcp = robot.get();
    d.arm = std::move(robot);
  }
  std::vector<std::string> ids;
  for (const auto& p : cell.model.fixture.psds) ids.push_back(p.id);
  d.psds = std::make_unique<PsdBox>(ids, cell.psd_box);
  if (cell.camera_driver == CameraDriver::folder) {
    d.camera = std::make_unique<FolderCamera>(cell.camera_folder, cell.model.camera, cell.camera_loop);
  } else {
    d.camera = std::make_unique<VideoCamera>(cell.video, cell.model.camera);
  }
  if (cell.laser_driver == LaserDriver::robot_tcp) {
    d.laser = std::make_unique<TcpRobotLaser>(*tcp);
  } else {
    d.laser = std::make_unique<PsdBoxLaser>(*d.psds);
  }
  return d;
}

}  // namespace pointcal::drivers
