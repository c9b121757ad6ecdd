#pragma once
/// Any robot controller behind the generic line-based TCP protocol
/// (docs/protocols/robot-tcp.md): an integrator's small script on the
/// controller side (KUKA, FANUC, UR, ...) answers HELLO, LIMITS, STATE,
/// JOINTS, MOVE and, optionally, LASER. This is the client, behind
/// servo::RobotArm and servo::Laser.
///
/// Joints in rad. Every request waits at most `reply_timeout_s` for its
/// reply (a MOVE: `move_timeout_s`). Failures throw DriverError: connection
/// refused or lost (connection), no reply (timeout, after which the
/// connection is closed, since the reply may still come), STATE other than
/// READY before a move (wrong_mode), ERR replies (refused / wrong_mode),
/// malformed replies (protocol).

#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "pointcal/drivers/socket.hpp"
#include "pointcal/servo/devices.hpp"

namespace pointcal::drivers {

struct TcpRobotOptions {
  Endpoint server{"127.0.0.1", 7000};
  double connect_timeout_s = 3.0;
  double reply_timeout_s = 2.0;
  double move_timeout_s = 60.0;
  double max_move_rad = 1e9;  ///< a target farther than this from the current reading (any joint) is refused
};

/// What STATE answers.
struct TcpRobotState {
  bool ready = false;
  std::string word;    ///< READY, BUSY, NOT_READY, ...
  std::string detail;  ///< the rest of the line
};

class TcpRobot final : public servo::RobotArm, public servo::MotionCounter {
 public:
  /// Connects, says HELLO (checks protocol version 1) and reads LIMITS.
  /// `limits_rad`, when given (from the robot model), must have the
  /// server's joint count; the tighter of the two applies per joint.
  TcpRobot(TcpRobotOptions options, std::optional<std::vector<std::pair<double, double>>> limits_rad = std::nullopt);

  int joint_count() const override { return static_cast<int>(limits_.size()); }
  std::vector<std::pair<double, double>> joint_limits() const override { return limits_; }
  Eigen::VectorXd read_joints() override;
  /// Checks STATE is READY, then MOVE; returns the settled readings of the reply.
  Eigen::VectorXd move_to(const Eigen::VectorXd& q_target) override;
  servo::MotionCount motion_count() const override;

  TcpRobotState state();
  /// LASER ON / LASER OFF (a server without a laser answers ERR: refused).
  void set_laser(bool on);
  /// The server's identification from HELLO (the words after "OK").
  const std::string& server_name() const { return hello_; }

 private:
  std::vector<std::string> request(const std::string& line, double timeout_s);
  Eigen::VectorXd parse_joints(const std::vector<std::string>& words, std::size_t first, const std::string& what);

  TcpRobotOptions options_;
  std::string name_;
  mutable std::mutex mutex_;
  TcpStream stream_;
  std::string hello_;
  std::vector<std::pair<double, double>> limits_;
  servo::MotionCount count_;
};

/// The laser switched through the TCP robot server (LASER ON / OFF).
class TcpRobotLaser final : public servo::Laser {
 public:
  explicit TcpRobotLaser(TcpRobot& robot) : robot_(robot) {}
  void set_on(bool on) override {
    robot_.set_laser(on);
    on_ = on;
  }
  bool is_on() const override { return on_; }

 private:
  TcpRobot& robot_;
  bool on_ = false;
};

}  // namespace pointcal::drivers
