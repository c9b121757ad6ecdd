#include "pointcal/drivers/peers/tcp_robot_server.hpp"

#include <optional>
#include <stdexcept>

#include "pointcal/drivers/driver_error.hpp"
#include "pointcal/drivers/line_protocol.hpp"

namespace pointcal::drivers::peers {
namespace {

// Error text on one line.
std::string one_line(std::string text) {
  for (char& c : text) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return text;
}

}  // namespace

TcpRobotServer::TcpRobotServer(servo::RobotArm& arm, servo::Laser* laser, TcpRobotServerOptions options)
    : arm_(arm), laser_(laser), options_(options), listener_(options.local, "TCP robot server") {
  thread_ = std::thread([this] { run(); });
}

TcpRobotServer::~TcpRobotServer() {
  stop_ = true;
  thread_.join();
}

void TcpRobotServer::set_ready(bool ready, const std::string& why) {
  std::lock_guard lock(mutex_);
  ready_ = ready;
  not_ready_why_ = why;
}

void TcpRobotServer::run() {
  while (!stop_) {
    std::optional<TcpStream> client;
    try {
      client = listener_.accept(Seconds(0.05));
    } catch (const DriverError&) {
      continue;
    }
    if (!client) continue;
    drop_ = false;
    try {
      while (!stop_ && !drop_) {
        const auto request = client->read_line(Seconds(0.05));
        if (!request || stalled_) continue;
        client->send(answer(*request) + "\n");
      }
    } catch (const DriverError&) {
      // The client went away: wait for the next one.
    }
  }
}

std::string TcpRobotServer::answer(const std::string& request) {
  const auto words = line::split(request);
  if (words.empty()) return "ERR BAD_REQUEST empty request";
  const std::string& verb = words[0];
  const auto locked = [this](auto&& f) {
    if (options_.arm_mutex) {
      std::lock_guard lock(*options_.arm_mutex);
      return f();
    }
    return f();
  };
  try {
    const int n = locked([&] { return arm_.joint_count(); });
    if (verb == "HELLO") return "OK pointcal-robot 1 " + std::to_string(n) + " " + options_.name;
    if (verb == "LIMITS") {
      std::string out = "OK";
      for (const auto& [lo, hi] : locked([&] { return arm_.joint_limits(); })) {
        out += " " + line::format(lo) + " " + line::format(hi);
      }
      return out;
    }
    if (verb == "STATE") {
      std::lock_guard lock(mutex_);
      return ready_ ? std::string("OK READY") : "OK NOT_READY " + not_ready_why_;
    }
    if (verb == "JOINTS") return "OK" + line::format(locked([&] { return arm_.read_joints(); }));
    if (verb == "MOVE") {
      {
        std::lock_guard lock(mutex_);
        if (!ready_) return "ERR NOT_READY " + not_ready_why_;
      }
      if (static_cast<int>(words.size()) != 1 + n) {
        return "ERR BAD_REQUEST MOVE needs " + std::to_string(n) + " joint values, got " +
               std::to_string(words.size() - 1);
      }
      Eigen::VectorXd q(n);
      for (int i = 0; i < n; ++i) q[i] = line::to_double(words[1 + i], "TCP robot server", "MOVE joint " + std::to_string(i + 1));
      try {
        const Eigen::VectorXd settled = locked([&] { return arm_.move_to(q); });
        ++moves_;
        return "OK" + line::format(settled);
      } catch (const std::invalid_argument& e) {
        return "ERR LIMIT " + one_line(e.what());
      }
    }
    if (verb == "LASER") {
      if (laser_ == nullptr) return "ERR NO_LASER this server switches no laser";
      if (words.size() != 2 || (words[1] != "ON" && words[1] != "OFF")) return "ERR BAD_REQUEST LASER ON|OFF";
      locked([&] {
        laser_->set_on(words[1] == "ON");
        return 0;
      });
      return "OK";
    }
    return "ERR BAD_REQUEST unknown request '" + verb + "'";
  } catch (const DriverError& e) {
    return "ERR BAD_REQUEST " + one_line(e.what());
  } catch (const std::exception& e) {
    return "ERR FAILED " + one_line(e.what());
  }
}

}  // namespace pointcal::drivers::peers
