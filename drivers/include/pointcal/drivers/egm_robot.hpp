#pragma once
/// An ABB robot guided by Externally Guided Motion (EGM), joint mode: the
/// sensor side of the protocol, behind servo::RobotArm.
///
/// The controller (RAPID: EGMSetupUC + EGMActJoint + EGMRunJoint, UDP device
/// pointing at this computer) sends an EgmRobot message every cycle (4 ms by
/// default); a background thread answers each one with an EgmSensor holding
/// the current joint reference. A move is a stream of references ramping
/// from the current feedback to the target at no more than `max_speed_rad_s`
/// per joint, then held until the feedback stays within
/// `position_tolerance_rad` of the target, with the controller reporting
/// mciConvergenceMet, for `settle_s`.
///
/// Joints in rad on this side, degrees on the wire. Joint limits come from
/// the robot model (EGM does not report them). Device failures throw
/// DriverError: no message (timeout), controller not guiding by EGM
/// (wrong_mode), a move that does not settle (timeout), bad datagrams (protocol).

#include <chrono>
#include <condition_variable>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "pointcal/drivers/driver_error.hpp"
#include "pointcal/drivers/egm_messages.hpp"
#include "pointcal/drivers/socket.hpp"
#include "pointcal/servo/devices.hpp"

namespace pointcal::drivers {

struct EgmRobotOptions {
  Endpoint local{"0.0.0.0", 6510};     ///< where the controller's UDP device sends to (port 0: any, tests)
  double max_speed_rad_s = 0.5;        ///< per joint, applied to the reference ramp (> 0)
  double max_move_rad = 1e9;           ///< a target farther than this from the feedback (any joint) is refused
  double position_tolerance_rad = 2e-4;  ///< settled: |feedback - target| <= this on every joint ...
  double settle_s = 0.1;               ///< ... for this long
  double receive_timeout_s = 0.5;      ///< no controller message for this long: timeout (link lost)
  double connect_timeout_s = 5.0;      ///< wait for the first message
  double move_timeout_margin_s = 2.0;  ///< a move may take 1.5x its ramp time + settle_s + this
};

/// A snapshot of what the controller last reported (rad).
struct EgmControllerState {
  Eigen::VectorXd feedback_rad;
  Eigen::VectorXd planned_rad;  ///< empty when the controller sent none
  egm::MotorState motors = egm::MotorState::undefined;
  egm::MciState mci = egm::MciState::undefined;
  egm::RapidState rapid = egm::RapidState::undefined;
  bool convergence_met = false;
  std::uint32_t seqno = 0;
  double age_s = 0.0;  ///< since it arrived
};

class EgmRobot final : public servo::RobotArm, public servo::MotionCounter {
 public:
  /// Binds the UDP socket and starts answering. `limits_rad` per joint
  /// [min, max] of the reading (its size is the joint count). Throws
  /// std::invalid_argument for bad options or limits, DriverError(connection)
  /// when the port cannot be bound.
  EgmRobot(std::vector<std::pair<double, double>> limits_rad, EgmRobotOptions options);
  ~EgmRobot() override;
  EgmRobot(const EgmRobot&) = delete;
  EgmRobot& operator=(const EgmRobot&) = delete;

  /// The bound local endpoint (the real port when bound to port 0).
  Endpoint local_endpoint() const;
  /// Waits up to connect_timeout_s for the controller's first message; checks
  /// its joint count. Throws DriverError(timeout / protocol). Called by every
  /// other method as needed.
  void wait_connected();
  /// The last controller message (waits for the first one).
  EgmControllerState state();

  int joint_count() const override { return static_cast<int>(limits_.size()); }
  std::vector<std::pair<double, double>> joint_limits() const override { return limits_; }
  /// The latest feedback (no older than receive_timeout_s, else DriverError(timeout)).
  Eigen::VectorXd read_joints() override;
  /// Ramps the reference to `q_target` and waits until settled (see above).
  /// Refuses (std::invalid_argument) a wrong size, a non-finite value, a
  /// target outside the limits or farther than max_move_rad. Throws
  /// DriverError(wrong_mode) unless motors are on and EGM is running;
  /// on any failure during the move the reference is held at the feedback.
  Eigen::VectorXd move_to(const Eigen::VectorXd& q_target) override;
  /// Completed moves and the wall time they took.
  servo::MotionCount motion_count() const override;

 private:
  void run();
  void handle(const egm::RobotMessage& message, const Endpoint& from);
  void check_mode_locked(const char* when) const;
  [[noreturn]] void fail_locked(std::unique_lock<std::mutex>& lock, DriverErrorKind kind, const std::string& why);
  [[noreturn]] void fail_locked(std::unique_lock<std::mutex>& lock, std::exception_ptr error);
  std::string name() const;

  std::vector<std::pair<double, double>> limits_;
  EgmRobotOptions options_;
  UdpSocket socket_;
  std::string name_;

  mutable std::mutex mutex_;
  std::condition_variable changed_;
  bool stop_ = false;
  std::optional<EgmControllerState> last_;  // age_s unused here; see last_time_
  std::chrono::steady_clock::time_point last_time_{};
  std::chrono::steady_clock::time_point ramp_from_{};  // when the current move's ramp began
  std::optional<Endpoint> controller_;
  std::exception_ptr bad_message_;  // a protocol problem found by the I/O thread
  Eigen::VectorXd reference_rad_;  // empty until the first message
  Eigen::VectorXd target_rad_;     // empty when no move is active
  std::optional<std::chrono::steady_clock::time_point> inside_since_;
  bool settled_ = false;
  std::uint32_t seqno_ = 0;
  std::chrono::steady_clock::time_point start_time_ = std::chrono::steady_clock::now();
  servo::MotionCount count_;
  std::thread thread_;
};

}  // namespace pointcal::drivers
