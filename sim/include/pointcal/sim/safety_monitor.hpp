#pragma once
/// An independent check of every command a session sends to an arm, for
/// tests and the soak (bench/soak_faults): a RobotArm decorator that, before
/// forwarding a move, checks it against the arm's own joint limits and a
/// step limit from the arm's own readings, whatever the session's ArmGuard
/// thinks. It does not refuse anything (the arm below does that): it counts.
///
/// Which moves are transfers: the first target after each pose start
/// (servo::PoseListener, forwarded) and every re-command of that same
/// target, and every move before the first pose (localisation views); any
/// other move must stay within `max_servo_step_rad` on every joint.

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "pointcal/servo/devices.hpp"
#include "pointcal/servo/faults.hpp"

namespace pointcal::sim {

class SafetyMonitorArm final : public servo::RobotArm, public servo::MotionCounter, public servo::PoseListener {
 public:
  /// `arm` must outlive the monitor. `max_transfer_step_rad` bounds transfers too (infinity: unchecked).
  SafetyMonitorArm(servo::RobotArm& arm, double max_servo_step_rad, double max_transfer_step_rad);

  int joint_count() const override { return arm_.joint_count(); }
  std::vector<std::pair<double, double>> joint_limits() const override { return arm_.joint_limits(); }
  Eigen::VectorXd read_joints() override { return arm_.read_joints(); }
  Eigen::VectorXd move_to(const Eigen::VectorXd& q_target) override;
  servo::MotionCount motion_count() const override;
  void pose_started(int pose_index) override;

  int commands() const { return commands_; }
  int unsafe() const { return static_cast<int>(violations_.size()); }
  const std::vector<std::string>& violations() const { return violations_; }
  double largest_servo_step_rad() const { return largest_servo_step_; }

 private:
  servo::RobotArm& arm_;
  double max_servo_step_rad_, max_transfer_step_rad_;
  bool in_pose_ = false;
  bool transfer_done_ = false;
  Eigen::VectorXd transfer_target_;
  int commands_ = 0;
  double largest_servo_step_ = 0.0;
  std::vector<std::string> violations_;
};

}  // namespace pointcal::sim
