#pragma once
/// A real cell as a file (docs/protocols/cell.md): what the pipeline is told
/// (robot, laser, camera, fixture: inline sections or paths to section files),
/// the session plan, and which drivers talk to which addresses. open_cell()
/// turns it into connected devices behind servo's interfaces.

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "pointcal/drivers/camera_sources.hpp"
#include "pointcal/drivers/egm_robot.hpp"
#include "pointcal/drivers/psd_box.hpp"
#include "pointcal/drivers/tcp_robot.hpp"
#include "pointcal/datasets/session_plan.hpp"
#include "pointcal/servo/cell_model.hpp"
#include "pointcal/servo/devices.hpp"
#include "pointcal/records/record.hpp"

namespace pointcal::drivers {

enum class RobotDriver { egm, tcp };
enum class CameraDriver { v4l2, gstreamer, folder };
enum class LaserDriver { robot_tcp, psd_box };

struct CellConfig {
  std::string file;                ///< where it was read from, for messages
  servo::CellModel model;          ///< nominal robot, laser mount, camera, fixture drawing
  records::HardwareNoise noise;      ///< `noise:` (defaults when absent)
  datasets::SessionPlan session;   ///< `session:`, read as a scenario's (poses_per_target optional)

  RobotDriver robot_driver = RobotDriver::egm;
  EgmRobotOptions egm;
  TcpRobotOptions tcp;
  PsdBoxOptions psd_box;
  CameraDriver camera_driver = CameraDriver::v4l2;
  VideoCameraOptions video;
  std::filesystem::path camera_folder;  ///< absolute
  bool camera_loop = false;
  LaserDriver laser_driver = LaserDriver::psd_box;
};

/// Reads and validates a cell file. Errors are datasets::FileError naming
/// the file and key path (e.g. "drivers.robot.driver: expected egm or tcp").
CellConfig load_cell_file(const std::filesystem::path& path);

/// The connected devices of a cell, owned together.
struct CellDevices {
  std::unique_ptr<servo::RobotArm> arm;
  std::unique_ptr<PsdBox> psds;
  std::unique_ptr<servo::Camera> camera;
  std::unique_ptr<servo::Laser> laser;
};

/// Connects every driver of `cell` (robot first). Throws DriverError naming
/// the device that fails; nothing moves.
CellDevices open_cell(const CellConfig& cell);

}  // namespace pointcal::drivers
