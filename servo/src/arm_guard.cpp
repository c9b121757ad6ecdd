#include "pointcal/servo/arm_guard.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace pointcal::servo {

ArmGuard::ArmGuard(RobotArm& arm, ArmGuardOptions options, FaultLog* faults)
    : arm_(arm), faults_(faults), counter_(dynamic_cast<MotionCounter*>(&arm)), options_(options),
      limits_(arm.joint_limits()) {
  if (!(options_.max_servo_step_rad > 0) || !(options_.max_transfer_step_rad > 0) || !(options_.limit_margin_rad >= 0))
    throw std::invalid_argument("ArmGuard: step limits must be positive and the margin not negative");
  if (!(options_.arrival_tolerance_rad > 0) || options_.max_move_retries < 0)
    throw std::invalid_argument("ArmGuard: the arrival tolerance must be positive and the retries not negative");
  if (static_cast<int>(limits_.size()) != arm.joint_count())
    throw std::invalid_argument("ArmGuard: the arm reports " + std::to_string(limits_.size()) + " limits for " +
                                std::to_string(arm.joint_count()) + " joints");
  if (counter_) start_count_ = counter_->motion_count();
  current_ = arm_.read_joints();
}

double ArmGuard::seconds() const {
  return counter_ ? counter_->motion_count().seconds - start_count_.seconds : wall_seconds_;
}

std::optional<Eigen::VectorXd> ArmGuard::refuse(std::string reason) {
  last_refusal_ = reason;
  refusals_.push_back(std::move(reason));
  return std::nullopt;
}

std::optional<std::string> ArmGuard::check(const Eigen::VectorXd& q_target, MoveKind kind) const {
  if (q_target.size() != static_cast<Eigen::Index>(limits_.size()))
    return "target has " + std::to_string(q_target.size()) + " joints, the arm " + std::to_string(limits_.size());
  if (!q_target.allFinite()) return std::string("target is not finite");
  for (std::size_t i = 0; i < limits_.size(); ++i) {
    const double q = q_target[static_cast<Eigen::Index>(i)];
    if (q < limits_[i].first + options_.limit_margin_rad || q > limits_[i].second - options_.limit_margin_rad) {
      std::ostringstream s;
      s << "joint " << i + 1 << " target " << q << " rad outside its limits [" << limits_[i].first << ", "
        << limits_[i].second << "] less margin " << options_.limit_margin_rad;
      return s.str();
    }
  }
  const double step = (q_target - current_).cwiseAbs().maxCoeff();
  const double limit = kind == MoveKind::servo ? options_.max_servo_step_rad : options_.max_transfer_step_rad;
  if (step > limit) {
    std::ostringstream s;
    s << (kind == MoveKind::servo ? "servo" : "transfer") << " step " << step << " rad exceeds the limit " << limit;
    return s.str();
  }
  return std::nullopt;
}

std::optional<Eigen::VectorXd> ArmGuard::move(const Eigen::VectorXd& q_target, MoveKind kind) {
  std::string last_fault;
  for (int attempt = 0; attempt <= options_.max_move_retries; ++attempt) {
    // Every command, re-commands included, passes the same checks from where the arm is.
    if (auto why = check(q_target, kind)) return refuse(*why);
    const double step = (q_target - current_).cwiseAbs().maxCoeff();
    const auto start = std::chrono::steady_clock::now();
    try {
      current_ = arm_.move_to(q_target);
    } catch (const DeviceRefusal& e) {
      wall_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      last_fault = std::string("the arm refused the move: ") + e.what();
      if (faults_) faults_->note(records::fault_kind::move_refused, last_fault);
      current_ = arm_.read_joints();
      continue;
    }
    wall_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ++moves_;
    double& largest = kind == MoveKind::servo ? largest_servo_step_ : largest_transfer_step_;
    largest = std::max(largest, step);
    const double miss = current_.size() == q_target.size() ? (current_ - q_target).cwiseAbs().maxCoeff()
                                                           : std::numeric_limits<double>::infinity();
    if (miss <= options_.arrival_tolerance_rad) return current_;
    std::ostringstream s;
    s << "the arm settled " << miss << " rad from the target (arrival tolerance " << options_.arrival_tolerance_rad
      << " rad)";
    last_fault = s.str();
    if (faults_) faults_->note(records::fault_kind::move_stopped_short, last_fault);
  }
  return refuse(last_fault + " after " + std::to_string(options_.max_move_retries) + " re-commands");
}

Eigen::VectorXd ArmGuard::read_joints() {
  current_ = arm_.read_joints();
  return current_;
}

}  // namespace pointcal::servo
