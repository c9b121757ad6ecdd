#pragma once
/// The controller side of ABB EGM (joint mode) over UDP, serving any
/// servo::RobotArm: a stand-in for an IRC5 running EGMRunJoint, for loopback
/// tests and for trying a sensor program without a robot.
///
/// Every cycle it sends an EgmRobot (feedback, planned reference, motor,
/// EGM and RAPID states) to the sensor and applies the latest EgmSensor
/// reference. Its motion model: a commanded position follows the reference
/// at `speed_rad_s` (reported as feedback while moving); once the reference
/// has arrived unchanged in `hold_cycles` cycles and the commanded position has
/// reached it, the arm behind it makes ONE move_to there and its settled
/// reading becomes the feedback. So one sensor-side move is one arm move
/// (the simulator's noise draws are those of an in-process session).
///
/// Faults for tests: set_modes (motors off, EGM stopped ...), set_silent
/// (stop sending: a lost link).

#include <atomic>
#include <mutex>
#include <string>
#include <thread>

#include <Eigen/Core>

#include "pointcal/drivers/egm_messages.hpp"
#include "pointcal/drivers/socket.hpp"
#include "pointcal/servo/devices.hpp"

namespace pointcal::drivers::peers {

struct EgmControllerPeerOptions {
  Endpoint sensor{"127.0.0.1", 6510};  ///< where the sensor listens
  Endpoint local{"127.0.0.1", 0};
  double cycle_s = 0.004;
  double speed_rad_s = 4.0;            ///< the controller's own joint speed limit
  int hold_cycles = 3;
  double convergence_rad = 2e-4;       ///< mciConvergenceMet when |feedback - reference| is below this
  std::mutex* arm_mutex = nullptr;     ///< locked around every call on the arm (shared world), optional
};

class EgmControllerPeer {
 public:
  /// Starts sending at once. `arm` must outlive the peer.
  EgmControllerPeer(servo::RobotArm& arm, EgmControllerPeerOptions options);
  ~EgmControllerPeer();
  EgmControllerPeer(const EgmControllerPeer&) = delete;
  EgmControllerPeer& operator=(const EgmControllerPeer&) = delete;

  void set_modes(egm::MotorState motors, egm::MciState mci, egm::RapidState rapid);
  void set_silent(bool silent);
  /// Arm moves made so far.
  int arm_moves() const { return arm_moves_.load(); }
  /// Sensor messages received so far.
  int references_received() const { return references_.load(); }

 private:
  void run();

  servo::RobotArm& arm_;
  EgmControllerPeerOptions options_;
  UdpSocket socket_;
  std::mutex mutex_;
  egm::MotorState motors_ = egm::MotorState::on;
  egm::MciState mci_ = egm::MciState::running;
  egm::RapidState rapid_ = egm::RapidState::running;
  bool silent_ = false;
  std::atomic<bool> stop_{false};
  std::atomic<int> arm_moves_{0}, references_{0};
  std::thread thread_;
};

}  // namespace pointcal::drivers::peers
