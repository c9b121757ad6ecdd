#include "pointcal/drivers/tcp_robot.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "pointcal/drivers/driver_error.hpp"
#include "joint_target.hpp"
#include "pointcal/drivers/line_protocol.hpp"

namespace pointcal::drivers {
namespace {

std::string join_from(const std::vector<std::string>& words, std::size_t first) {
  std::string out;
  for (std::size_t i = first; i < words.size(); ++i) out += (out.empty() ? "" : " ") + words[i];
  return out;
}

}  // namespace

TcpRobot::TcpRobot(TcpRobotOptions options, std::optional<std::vector<std::pair<double, double>>> limits_rad)
    : options_(options),
      name_("TCP robot " + options.server.to_string()),
      stream_(TcpStream::connect(options.server, Seconds(options.connect_timeout_s), name_)) {
  const auto hello = request("HELLO 1", options_.reply_timeout_s);
  // OK pointcal-robot 1 <joint count> [free text]
  if (hello.size() < 4 || hello[1] != "pointcal-robot") {
    throw DriverError(DriverErrorKind::protocol, name_, "HELLO: expected 'OK pointcal-robot 1 <joints>', got '" +
                                                            join_from(hello, 0) + "'");
  }
  if (hello[2] != "1") {
    throw DriverError(DriverErrorKind::protocol, name_, "HELLO: the server speaks protocol version " + hello[2] +
                                                            ", this client version 1");
  }
  const auto n = line::to_uint(hello[3], name_, "HELLO joint count");
  if (n == 0 || n > 64) throw DriverError(DriverErrorKind::protocol, name_, "HELLO: joint count " + hello[3]);
  hello_ = join_from(hello, 1);
  const auto words = request("LIMITS", options_.reply_timeout_s);
  if (words.size() != 1 + 2 * n) {
    throw DriverError(DriverErrorKind::protocol, name_, "LIMITS: expected " + std::to_string(2 * n) +
                                                            " numbers (min max per joint), got " +
                                                            std::to_string(words.size() - 1));
  }
  for (std::size_t i = 0; i < n; ++i) {
    const std::string what = "LIMITS joint " + std::to_string(i + 1);
    const double lo = line::to_double(words[1 + 2 * i], name_, what);
    const double hi = line::to_double(words[2 + 2 * i], name_, what);
    if (lo > hi) throw DriverError(DriverErrorKind::protocol, name_, what + ": min > max");
    limits_.emplace_back(lo, hi);
  }
  if (limits_rad) {
    if (limits_rad->size() != n) {
      throw DriverError(DriverErrorKind::protocol, name_, "the server reports " + std::to_string(n) +
                                                              " joints, the robot model has " +
                                                              std::to_string(limits_rad->size()));
    }
    for (std::size_t i = 0; i < n; ++i) {
      limits_[i].first = std::max(limits_[i].first, (*limits_rad)[i].first);
      limits_[i].second = std::min(limits_[i].second, (*limits_rad)[i].second);
      if (limits_[i].first > limits_[i].second) {
        throw DriverError(DriverErrorKind::protocol, name_, "joint " + std::to_string(i + 1) +
                                                                ": the server's and the model's limits do not overlap");
      }
    }
  }
}

std::vector<std::string> TcpRobot::request(const std::string& line_text, double timeout_s) {
  std::lock_guard lock(mutex_);
  if (!stream_.is_open()) throw DriverError(DriverErrorKind::connection, name_, "connection is closed");
  stream_.send(line_text + "\n");
  const auto reply = stream_.read_line(Seconds(timeout_s));
  const std::string verb = line::split(line_text).front();
  if (!reply) {
    // A late reply would be taken for the next request's: drop the connection.
    stream_.close();
    throw DriverError(DriverErrorKind::timeout, name_, verb + ": no reply within " + line::format(timeout_s) +
                                                           " s; connection closed");
  }
  auto words = line::split(*reply);
  if (!words.empty() && words[0] == "OK") return words;
  if (words.size() >= 2 && words[0] == "ERR") {
    const std::string& code = words[1];
    const std::string text = verb + ": the server refuses (" + code + "): " + join_from(words, 2);
    if (code == "NOT_READY") throw DriverError(DriverErrorKind::wrong_mode, name_, text);
    if (code == "LIMIT" || code == "BAD_REQUEST" || code == "NO_LASER") {
      throw DriverError(DriverErrorKind::refused, name_, text);
    }
    throw DriverError(DriverErrorKind::protocol, name_, text);
  }
  throw DriverError(DriverErrorKind::protocol, name_, verb + ": reply is neither 'OK ...' nor 'ERR <code> ...': '" +
                                                          *reply + "'");
}

Eigen::VectorXd TcpRobot::parse_joints(const std::vector<std::string>& words, std::size_t first, const std::string& what) {
  if (words.size() != first + limits_.size()) {
    throw DriverError(DriverErrorKind::protocol, name_, what + ": expected " + std::to_string(limits_.size()) +
                                                            " joint values, got " + std::to_string(words.size() - first));
  }
  Eigen::VectorXd q(static_cast<Eigen::Index>(limits_.size()));
  for (std::size_t i = 0; i < limits_.size(); ++i) {
    q[static_cast<Eigen::Index>(i)] = line::to_double(words[first + i], name_, what + " joint " + std::to_string(i + 1));
  }
  return q;
}

Eigen::VectorXd TcpRobot::read_joints() { return parse_joints(request("JOINTS", options_.reply_timeout_s), 1, "JOINTS"); }

TcpRobotState TcpRobot::state() {
  const auto words = request("STATE", options_.reply_timeout_s);
  if (words.size() < 2) throw DriverError(DriverErrorKind::protocol, name_, "STATE: empty reply");
  return TcpRobotState{words[1] == "READY", words[1], join_from(words, 2)};
}

Eigen::VectorXd TcpRobot::move_to(const Eigen::VectorXd& q_target) {
  detail::check_joint_target(name_, q_target, limits_);
  const TcpRobotState s = state();
  if (!s.ready) {
    throw DriverError(DriverErrorKind::wrong_mode, name_, "the controller is not ready for motion: " + s.word +
                                                              (s.detail.empty() ? "" : " " + s.detail));
  }
  if (options_.max_move_rad < 1e9) {
    const Eigen::VectorXd now = read_joints();
    Eigen::Index worst = 0;
    const double far = (q_target - now).cwiseAbs().maxCoeff(&worst);
    if (far > options_.max_move_rad) {
      throw std::invalid_argument(name_ + ": move_to: joint " + std::to_string(worst + 1) + " would move " +
                                  line::format(far) + " rad, more than the step limit max_move_rad = " +
                                  line::format(options_.max_move_rad));
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  const Eigen::VectorXd settled = parse_joints(request("MOVE" + line::format(q_target), options_.move_timeout_s), 1, "MOVE");
  std::lock_guard lock(mutex_);
  count_.moves += 1;
  count_.seconds += Seconds(std::chrono::steady_clock::now() - t0).count();
  return settled;
}

servo::MotionCount TcpRobot::motion_count() const {
  std::lock_guard lock(mutex_);
  return count_;
}

void TcpRobot::set_laser(bool on) { request(on ? "LASER ON" : "LASER OFF", options_.reply_timeout_s); }

}  // namespace pointcal::drivers
