#pragma once
/// The box side of the PSD streaming protocol (docs/protocols/psd-box.md),
/// serving any servo::PsdArray (and, optionally, a servo::Laser): a
/// stand-in for the acquisition module, for loopback tests and for trying a
/// client without hardware.
///
/// It samples the array `rate_hz` times a second and streams one line per
/// PSD (UDP: one datagram per frame to the latest subscriber; TCP: to the
/// connected client). Faults for tests: set_frozen (keeps sending the last
/// frame: sequence numbers advance, time stamps and values do not),
/// set_silent (sends nothing).

#include <atomic>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "pointcal/drivers/psd_box.hpp"
#include "pointcal/drivers/socket.hpp"
#include "pointcal/servo/devices.hpp"

namespace pointcal::drivers::peers {

struct PsdBoxServerOptions {
  Transport transport = Transport::udp;
  Endpoint local{"127.0.0.1", 0};
  double rate_hz = 200.0;
  std::mutex* device_mutex = nullptr;  ///< locked around every call on the array and laser, optional
};

class PsdBoxServer {
 public:
  /// Starts at once. `psds` (and `laser`, may be null) must outlive the server.
  PsdBoxServer(servo::PsdArray& psds, servo::Laser* laser, PsdBoxServerOptions options);
  ~PsdBoxServer();
  PsdBoxServer(const PsdBoxServer&) = delete;
  PsdBoxServer& operator=(const PsdBoxServer&) = delete;

  Endpoint local_endpoint() const;
  void set_frozen(bool frozen) { frozen_ = frozen; }
  void set_silent(bool silent) { silent_ = silent; }
  /// Frames sampled from the array so far.
  long long frames() const { return frames_.load(); }

 private:
  void run();
  std::string frame_text(double box_time_s);
  void take_command(const std::string& text, const Endpoint* from);

  servo::PsdArray& psds_;
  servo::Laser* laser_;
  PsdBoxServerOptions options_;
  std::optional<UdpSocket> udp_;
  std::optional<TcpListener> listener_;
  std::optional<Endpoint> subscriber_;
  std::string last_frame_;
  unsigned long long seq_ = 0;
  std::atomic<bool> frozen_{false}, silent_{false}, stop_{false};
  std::atomic<long long> frames_{0};
  std::thread thread_;
};

}  // namespace pointcal::drivers::peers
