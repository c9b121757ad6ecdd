#pragma once
/// A guard around the RobotArm: whatever the estimates say, the arm is never
/// commanded outside its joint limits (less a margin) nor a servo step larger
/// than the configured limit. Refused commands are counted with their reason
/// and the arm does not move.
///
/// Units: rad, s.

#include <chrono>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "pointcal/servo/devices.hpp"
#include "pointcal/servo/faults.hpp"

namespace pointcal::servo {

struct ArmGuardOptions {
  double max_servo_step_rad = 0.05;  ///< largest joint change of one alignment step
  /// Largest joint change of a transfer to a planned pose (checked by the
  /// planner for clearance); infinity allows any planned transfer.
  double max_transfer_step_rad = std::numeric_limits<double>::infinity();
  double limit_margin_rad = 0.0;     ///< targets stay this far inside the limits
  /// Settled readings farther than this from the target on any joint: the
  /// arm stopped short (a fault); the target is commanded again, from where
  /// the arm is, under the same checks. Above a driver's own settling tolerance.
  double arrival_tolerance_rad = 5e-4;
  /// Re-commands after a DeviceRefusal or a stop short before the move fails.
  int max_move_retries = 3;
};

enum class MoveKind { servo, transfer };

class ArmGuard {
 public:
  /// Reads the limits and current joints from `arm` (which must outlive the guard).
  /// Faults (refusals, stops short) are noted in `faults` when given (it must outlive the guard).
  explicit ArmGuard(RobotArm& arm, ArmGuardOptions options = {}, FaultLog* faults = nullptr);

  /// Moves when `q_target` is finite, of the right size, inside the limits
  /// (less the margin) and within the step limit of `kind` from the current
  /// readings; returns the settled readings. Otherwise refuses: returns
  /// nullopt, counts it and keeps the reason (last_refusal()).
  /// A DeviceRefusal from the arm, or settled readings beyond the arrival
  /// tolerance, is a fault: noted, and the target commanded again (each
  /// re-command checked as a fresh move) up to max_move_retries times; then
  /// the move is refused with the last fault as the reason.
  std::optional<Eigen::VectorXd> move(const Eigen::VectorXd& q_target, MoveKind kind);

  /// Fresh readings from the arm (also updates current()).
  Eigen::VectorXd read_joints();
  const Eigen::VectorXd& current() const { return current_; }
  const std::vector<std::pair<double, double>>& limits() const { return limits_; }
  const ArmGuardOptions& options() const { return options_; }

  int moves() const { return moves_; }
  /// Robot time: the arm's own count when it is a MotionCounter, else wall time in move().
  double seconds() const;
  int refused() const { return static_cast<int>(refusals_.size()); }
  const std::vector<std::string>& refusals() const { return refusals_; }
  const std::string& last_refusal() const { return last_refusal_; }
  /// Largest joint change of any servo / transfer move actually commanded (rad).
  double largest_servo_step() const { return largest_servo_step_; }
  double largest_transfer_step() const { return largest_transfer_step_; }

 private:
  std::optional<Eigen::VectorXd> refuse(std::string reason);
  std::optional<std::string> check(const Eigen::VectorXd& q_target, MoveKind kind) const;

  RobotArm& arm_;
  FaultLog* faults_ = nullptr;
  MotionCounter* counter_ = nullptr;
  MotionCount start_count_;
  ArmGuardOptions options_;
  std::vector<std::pair<double, double>> limits_;
  Eigen::VectorXd current_;
  int moves_ = 0;
  double wall_seconds_ = 0.0;
  double largest_servo_step_ = 0.0, largest_transfer_step_ = 0.0;
  std::vector<std::string> refusals_;
  std::string last_refusal_;
};

}  // namespace pointcal::servo
