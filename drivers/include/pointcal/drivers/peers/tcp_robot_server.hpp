#pragma once
/// The server side of the generic TCP robot protocol
/// (docs/protocols/robot-tcp.md), serving any servo::RobotArm (and,
/// optionally, a servo::Laser): the reference an integrator's bridge script
/// can be compared with, and the simulated peer of the loopback tests.
///
/// One client at a time; a new connection is served when the previous one
/// closes. Faults for tests: set_ready(false, why) (STATE NOT_READY, MOVE
/// refused), set_stalled (reads requests, answers nothing), drop_client
/// (closes the connection at once).

#include <atomic>
#include <mutex>
#include <string>
#include <thread>

#include "pointcal/drivers/socket.hpp"
#include "pointcal/servo/devices.hpp"

namespace pointcal::drivers::peers {

struct TcpRobotServerOptions {
  Endpoint local{"127.0.0.1", 0};
  std::string name = "pointcal-peer";  ///< free text after the joint count in HELLO
  std::mutex* arm_mutex = nullptr;     ///< locked around every call on the arm and laser, optional
};

class TcpRobotServer {
 public:
  /// Listens at once. `arm` (and `laser`, may be null) must outlive the server.
  TcpRobotServer(servo::RobotArm& arm, servo::Laser* laser, TcpRobotServerOptions options);
  ~TcpRobotServer();
  TcpRobotServer(const TcpRobotServer&) = delete;
  TcpRobotServer& operator=(const TcpRobotServer&) = delete;

  Endpoint local_endpoint() const { return listener_.local_endpoint(); }
  void set_ready(bool ready, const std::string& why = "");
  void set_stalled(bool stalled) { stalled_ = stalled; }
  void drop_client() { drop_ = true; }
  int moves() const { return moves_.load(); }

 private:
  void run();
  std::string answer(const std::string& request);

  servo::RobotArm& arm_;
  servo::Laser* laser_;
  TcpRobotServerOptions options_;
  TcpListener listener_;
  std::mutex mutex_;
  bool ready_ = true;
  std::string not_ready_why_;
  std::atomic<bool> stalled_{false}, drop_{false}, stop_{false};
  std::atomic<int> moves_{0};
  std::thread thread_;
};

}  // namespace pointcal::drivers::peers
