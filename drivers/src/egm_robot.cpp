#include "pointcal/drivers/egm_robot.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "pointcal/drivers/driver_error.hpp"
#include "joint_target.hpp"

namespace pointcal::drivers {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kRadPerDeg = M_PI / 180.0;

Eigen::VectorXd to_rad(const std::vector<double>& deg) {
  Eigen::VectorXd q(static_cast<Eigen::Index>(deg.size()));
  for (std::size_t i = 0; i < deg.size(); ++i) q[static_cast<Eigen::Index>(i)] = deg[i] * kRadPerDeg;
  return q;
}

std::vector<double> to_deg(const Eigen::VectorXd& rad) {
  std::vector<double> deg(static_cast<std::size_t>(rad.size()));
  for (Eigen::Index i = 0; i < rad.size(); ++i) deg[static_cast<std::size_t>(i)] = rad[i] / kRadPerDeg;
  return deg;
}

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

}  // namespace

EgmRobot::EgmRobot(std::vector<std::pair<double, double>> limits_rad, EgmRobotOptions options)
    : limits_(std::move(limits_rad)),
      options_(options),
      socket_(options.local, "EGM robot (UDP " + options.local.to_string() + ")"),
      name_("EGM robot (UDP " + socket_.local_endpoint().to_string() + ")") {
  if (limits_.empty()) throw std::invalid_argument(name_ + ": no joints (empty joint limits)");
  for (std::size_t i = 0; i < limits_.size(); ++i) {
    if (!std::isfinite(limits_[i].first) || !std::isfinite(limits_[i].second) || limits_[i].first > limits_[i].second) {
      throw std::invalid_argument(name_ + ": joint " + std::to_string(i + 1) + " limits are not a finite [min, max]");
    }
  }
  const auto positive = [&](double v, const char* what) {
    if (!(v > 0.0) || !std::isfinite(v)) throw std::invalid_argument(name_ + ": " + what + " must be a positive number");
  };
  positive(options_.max_speed_rad_s, "max_speed_rad_s");
  positive(options_.max_move_rad, "max_move_rad");
  positive(options_.position_tolerance_rad, "position_tolerance_rad");
  positive(options_.receive_timeout_s, "receive_timeout_s");
  positive(options_.connect_timeout_s, "connect_timeout_s");
  if (!(options_.settle_s >= 0.0)) throw std::invalid_argument(name_ + ": settle_s must be >= 0");
  thread_ = std::thread([this] { run(); });
}

EgmRobot::~EgmRobot() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  thread_.join();
}

Endpoint EgmRobot::local_endpoint() const { return socket_.local_endpoint(); }

std::string EgmRobot::name() const { return name_; }

void EgmRobot::run() {
  while (true) {
    {
      std::lock_guard lock(mutex_);
      if (stop_) return;
    }
    Endpoint from;
    std::optional<std::string> datagram;
    try {
      datagram = socket_.receive(Seconds(0.02), &from);
    } catch (const DriverError&) {
      std::lock_guard lock(mutex_);
      bad_message_ = std::current_exception();
      changed_.notify_all();
      continue;
    }
    if (!datagram) {
      std::lock_guard lock(mutex_);
      changed_.notify_all();  // lets waiters check their deadlines
      continue;
    }
    try {
      handle(egm::decode_robot(*datagram, name_), from);
    } catch (const std::exception&) {
      std::lock_guard lock(mutex_);
      bad_message_ = std::current_exception();
      changed_.notify_all();
    }
  }
}

// One controller cycle: record the feedback, advance the reference ramp,
// judge settling, answer with the reference.
void EgmRobot::handle(const egm::RobotMessage& message, const Endpoint& from) {
  std::unique_lock lock(mutex_);
  const auto now = Clock::now();
  // The ramp advances by the time since the last cycle, but never by time
  // that passed before the move began.
  const double dt = last_ ? std::clamp(Seconds(now - std::max(last_time_, ramp_from_)).count(), 0.0, 0.05) : 0.0;
  EgmControllerState s;
  s.feedback_rad = to_rad(message.feedback_joints_deg);
  s.planned_rad = to_rad(message.planned_joints_deg);
  s.motors = message.motors;
  s.mci = message.mci;
  s.rapid = message.rapid;
  s.convergence_met = message.convergence_met;
  s.seqno = message.seqno;
  if (s.feedback_rad.size() != joint_count()) {
    bad_message_ = std::make_exception_ptr(DriverError(
        DriverErrorKind::protocol, name_,
        "the controller reports " + std::to_string(s.feedback_rad.size()) + " joints, the robot model has " +
            std::to_string(joint_count())));
    changed_.notify_all();
    return;
  }
  last_ = s;
  last_time_ = now;
  controller_ = from;
  // Until the first move, hold where the controller is.
  if (reference_rad_.size() == 0) reference_rad_ = s.feedback_rad;
  if (target_rad_.size() != 0 && !settled_) {
    const double max_step = options_.max_speed_rad_s * dt;
    const Eigen::VectorXd remaining = target_rad_ - reference_rad_;
    const double far = remaining.cwiseAbs().maxCoeff();
    // Scale the whole step so that every joint arrives together (straight line in joint space).
    reference_rad_ = far <= max_step ? target_rad_ : Eigen::VectorXd(reference_rad_ + remaining * (max_step / far));
    const bool at_target = reference_rad_ == target_rad_;
    // Settled: the reference is at the target, the feedback within tolerance
    // of it and the controller itself reports convergence (mciConvergenceMet).
    const bool inside = s.convergence_met &&
                        (s.feedback_rad - target_rad_).cwiseAbs().maxCoeff() <= options_.position_tolerance_rad;
    if (at_target && inside) {
      if (!inside_since_) inside_since_ = now;
      if (Seconds(now - *inside_since_).count() >= options_.settle_s) settled_ = true;
    } else {
      inside_since_.reset();
    }
  }
  egm::SensorMessage reply;
  reply.seqno = ++seqno_;
  reply.time_ms = static_cast<std::uint32_t>(std::chrono::duration_cast<std::chrono::milliseconds>(now - start_time_).count());
  reply.planned_joints_deg = to_deg(reference_rad_);
  const std::string bytes = egm::encode(reply);
  changed_.notify_all();
  lock.unlock();
  try {
    socket_.send_to(bytes, from);
  } catch (const DriverError&) {
    std::lock_guard relock(mutex_);
    bad_message_ = std::current_exception();
  }
}

void EgmRobot::fail_locked(std::unique_lock<std::mutex>& lock, DriverErrorKind kind, const std::string& why) {
  // Stop where we are: hold the reference at the last feedback.
  if (last_) reference_rad_ = last_->feedback_rad;
  target_rad_.resize(0);
  settled_ = false;
  inside_since_.reset();
  lock.unlock();
  throw DriverError(kind, name_, why);
}

void EgmRobot::fail_locked(std::unique_lock<std::mutex>& lock, std::exception_ptr error) {
  if (last_) reference_rad_ = last_->feedback_rad;
  target_rad_.resize(0);
  settled_ = false;
  inside_since_.reset();
  bad_message_ = nullptr;  // reported once
  lock.unlock();
  std::rethrow_exception(error);
}

void EgmRobot::wait_connected() {
  std::unique_lock lock(mutex_);
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(Seconds(options_.connect_timeout_s));
  while (!last_) {
    if (bad_message_) fail_locked(lock, bad_message_);
    if (Clock::now() >= deadline) {
      fail_locked(lock, DriverErrorKind::timeout,
                  "no EGM message from the controller within " + fmt(options_.connect_timeout_s) +
                      " s (is the RAPID program running EGMRunJoint with its UDP device pointing at this port?)");
    }
    changed_.wait_for(lock, std::chrono::milliseconds(20));
  }
}

EgmControllerState EgmRobot::state() {
  wait_connected();
  std::lock_guard lock(mutex_);
  EgmControllerState s = *last_;
  s.age_s = Seconds(Clock::now() - last_time_).count();
  return s;
}

Eigen::VectorXd EgmRobot::read_joints() {
  wait_connected();
  std::unique_lock lock(mutex_);
  const double age = Seconds(Clock::now() - last_time_).count();
  if (age > options_.receive_timeout_s) {
    fail_locked(lock, DriverErrorKind::timeout,
                "no message from the controller for " + fmt(age) + " s (link lost or EGM stopped)");
  }
  return last_->feedback_rad;
}

void EgmRobot::check_mode_locked(const char* when) const {
  if (last_->motors != egm::MotorState::on || last_->mci != egm::MciState::running ||
      last_->rapid == egm::RapidState::stopped) {
    throw DriverError(DriverErrorKind::wrong_mode, name_,
                      std::string("the controller is not guided by EGM ") + when + ": " + egm::to_string(last_->motors) +
                          ", " + egm::to_string(last_->mci) + ", " + egm::to_string(last_->rapid) +
                          " (needs MOTORS_ON and MCI_RUNNING: motors on, RAPID program in EGMRunJoint)");
  }
}

Eigen::VectorXd EgmRobot::move_to(const Eigen::VectorXd& q_target) {
  detail::check_joint_target(name_, q_target, limits_);
  wait_connected();
  const auto t0 = Clock::now();
  std::unique_lock lock(mutex_);
  if (Seconds(t0 - last_time_).count() > options_.receive_timeout_s) {
    fail_locked(lock, DriverErrorKind::timeout, "no message from the controller for " +
                                                    fmt(Seconds(t0 - last_time_).count()) + " s (link lost?)");
  }
  check_mode_locked("before the move");
  const Eigen::VectorXd distance = (q_target - last_->feedback_rad).cwiseAbs();
  Eigen::Index worst = 0;
  const double far = distance.maxCoeff(&worst);
  if (far > options_.max_move_rad) {
    lock.unlock();
    throw std::invalid_argument(name_ + ": move_to: joint " + std::to_string(worst + 1) + " would move " + fmt(far) +
                                " rad, more than the step limit max_move_rad = " + fmt(options_.max_move_rad));
  }
  // Start the ramp from where the arm is, not from an older reference.
  reference_rad_ = last_->feedback_rad;
  ramp_from_ = Clock::now();
  target_rad_ = q_target;
  settled_ = false;
  inside_since_.reset();
  const double budget = 1.5 * far / options_.max_speed_rad_s + options_.settle_s + options_.move_timeout_margin_s;
  const auto deadline = t0 + std::chrono::duration_cast<Clock::duration>(Seconds(budget));
  while (!settled_) {
    const auto now = Clock::now();
    if (bad_message_) fail_locked(lock, bad_message_);
    if (Seconds(now - last_time_).count() > options_.receive_timeout_s) {
      fail_locked(lock, DriverErrorKind::timeout,
                  "no message from the controller for " + fmt(Seconds(now - last_time_).count()) +
                      " s during the move (link lost or EGM stopped); reference held");
    }
    if (last_->motors != egm::MotorState::on || last_->mci != egm::MciState::running ||
        last_->rapid == egm::RapidState::stopped) {
      const std::string why = std::string("the controller left EGM guidance during the move: ") +
                              egm::to_string(last_->motors) + ", " + egm::to_string(last_->mci) + ", " +
                              egm::to_string(last_->rapid);
      fail_locked(lock, DriverErrorKind::wrong_mode, why);
    }
    if (now >= deadline) {
      const double off = (last_->feedback_rad - q_target).cwiseAbs().maxCoeff();
      fail_locked(lock, DriverErrorKind::timeout,
                  "the arm did not settle within " + fmt(budget) + " s: feedback " + fmt(off) +
                      " rad from the target (tolerance " + fmt(options_.position_tolerance_rad) + " rad)");
    }
    changed_.wait_for(lock, std::chrono::milliseconds(20));
  }
  const Eigen::VectorXd settled = last_->feedback_rad;
  reference_rad_ = target_rad_;  // keep holding the target
  target_rad_.resize(0);
  settled_ = false;
  count_.moves += 1;
  count_.seconds += Seconds(Clock::now() - t0).count();
  return settled;
}

servo::MotionCount EgmRobot::motion_count() const {
  std::lock_guard lock(mutex_);
  return count_;
}

}  // namespace pointcal::drivers
