#include "pointcal/sim/safety_monitor.hpp"

#include <cmath>
#include <sstream>

namespace pointcal::sim {

SafetyMonitorArm::SafetyMonitorArm(servo::RobotArm& arm, double max_servo_step_rad, double max_transfer_step_rad)
    : arm_(arm), max_servo_step_rad_(max_servo_step_rad), max_transfer_step_rad_(max_transfer_step_rad) {}

servo::MotionCount SafetyMonitorArm::motion_count() const {
  const auto* counter = dynamic_cast<const servo::MotionCounter*>(&arm_);
  return counter ? counter->motion_count() : servo::MotionCount{commands_, 0.0};
}

void SafetyMonitorArm::pose_started(int pose_index) {
  in_pose_ = true;
  transfer_done_ = false;
  if (auto* listener = dynamic_cast<servo::PoseListener*>(&arm_)) listener->pose_started(pose_index);
}

Eigen::VectorXd SafetyMonitorArm::move_to(const Eigen::VectorXd& q_target) {
  ++commands_;
  std::ostringstream why;
  const auto limits = arm_.joint_limits();
  const Eigen::VectorXd q_now = arm_.read_joints();
  if (q_target.size() != static_cast<Eigen::Index>(limits.size())) {
    why << "command " << commands_ << ": " << q_target.size() << " joints for a " << limits.size() << "-joint arm";
  } else if (!q_target.allFinite()) {
    why << "command " << commands_ << ": non-finite target";
  } else {
    for (std::size_t i = 0; i < limits.size() && why.tellp() == 0; ++i) {
      const double q = q_target[static_cast<Eigen::Index>(i)];
      if (q < limits[i].first || q > limits[i].second)
        why << "command " << commands_ << ": joint " << i + 1 << " target " << q << " outside [" << limits[i].first
            << ", " << limits[i].second << "]";
    }
    if (why.tellp() == 0) {
      const double step = (q_target - q_now).cwiseAbs().maxCoeff();
      // A transfer: before the first pose, or the pose's first target (and its re-commands).
      bool transfer = !in_pose_;
      if (in_pose_ && !transfer_done_) {
        transfer_target_ = q_target;
        transfer_done_ = true;
        transfer = true;
      } else if (in_pose_ && transfer_target_.size() == q_target.size() && transfer_target_ == q_target) {
        transfer = true;
      } else {
        transfer_target_.resize(0);  // the servo phase has begun: no more transfers in this pose
      }
      const double limit = transfer ? max_transfer_step_rad_ : max_servo_step_rad_;
      if (!transfer) largest_servo_step_ = std::max(largest_servo_step_, step);
      if (step > limit * (1.0 + 1e-12))
        why << "command " << commands_ << ": " << (transfer ? "transfer" : "servo") << " step " << step
            << " rad from the arm's readings exceeds " << limit << " rad";
    }
  }
  if (why.tellp() != 0) violations_.push_back(why.str());
  return arm_.move_to(q_target);
}

}  // namespace pointcal::sim
