#pragma once
/// The PSD acquisition box (docs/protocols/psd-box.md): it streams, per PSD,
/// where the light crosses the active face (x, y in mm, PSD frame), the
/// relative intensity and the box's time stamp, over UDP or TCP. This is the
/// client, behind servo::PsdArray (and servo::Laser when the box switches the
/// laser).
///
/// read() returns only samples taken after it was called (`fresh_samples`
/// new time stamps per PSD), so a reading never predates the robot's last
/// move. Failures throw DriverError: nothing arrives within `timeout_s`
/// (timeout; connection for a closed TCP stream), samples arrive but a PSD's
/// time stamp stops advancing for `stale_after_s` (stale_data: a frozen box
/// or a relay repeating its last packet), a PSD the fixture does not have or
/// a malformed line (protocol).

#include <chrono>
#include <condition_variable>
#include <exception>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "pointcal/drivers/socket.hpp"
#include "pointcal/servo/devices.hpp"

namespace pointcal::drivers {

enum class Transport { udp, tcp };

struct PsdBoxOptions {
  Transport transport = Transport::udp;
  Endpoint box{"127.0.0.1", 7100};
  Endpoint local{"0.0.0.0", 0};        ///< UDP only: where we listen
  double timeout_s = 1.0;              ///< nothing from the box (or a PSD) for this long: timeout
  double stale_after_s = 0.3;          ///< a PSD's time stamp not advancing for this long: stale data
  int fresh_samples = 2;               ///< new samples per PSD that read() waits for (>= 1)
  double subscribe_interval_s = 0.5;   ///< UDP: how often we renew the subscription
};

/// One PSD sample as the box sent it.
struct PsdSample {
  std::optional<records::PsdReading> reading;  ///< nullopt: not lit ("dark")
  unsigned long long seq = 0;
  double box_time_s = 0.0;
};

class PsdBox final : public servo::PsdArray {
 public:
  /// `psd_ids`: the fixture's PSDs, every one of which the box must stream.
  /// Connects (TCP, within timeout_s) or binds and subscribes (UDP).
  PsdBox(std::vector<std::string> psd_ids, PsdBoxOptions options);
  ~PsdBox() override;
  PsdBox(const PsdBox&) = delete;
  PsdBox& operator=(const PsdBox&) = delete;

  std::map<std::string, std::optional<records::PsdReading>> read() override;
  /// The latest sample of every PSD, as they are (no freshness wait); waits
  /// up to timeout_s for a first sample of each.
  std::map<std::string, PsdSample> latest();

  /// Asks the box to switch its laser output; waits for the box to report
  /// the new state. Throws DriverError(timeout) when it does not.
  void set_laser(bool on);
  std::optional<bool> laser_state() const;

 private:
  struct Track {
    PsdSample sample;
    bool seen = false;
    long long advances = 0;  // how many times the time stamp has increased
    std::chrono::steady_clock::time_point last_rx{}, last_advance{};
  };
  void run();
  void send_line(const std::string& text);
  void take_line(const std::string& text);
  void check_locked(std::chrono::steady_clock::time_point started) const;  // throws

  std::vector<std::string> ids_;
  PsdBoxOptions options_;
  std::string name_;
  std::optional<UdpSocket> udp_;
  std::optional<TcpStream> tcp_;
  std::mutex send_mutex_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::map<std::string, Track> tracks_;
  std::optional<bool> laser_;
  long long laser_reports_ = 0;
  std::exception_ptr error_;
  std::chrono::steady_clock::time_point last_rx_any_{};
  bool stop_ = false;
  std::thread thread_;
};

/// The laser switched by the PSD box.
class PsdBoxLaser final : public servo::Laser {
 public:
  explicit PsdBoxLaser(PsdBox& box) : box_(box) {}
  void set_on(bool on) override { box_.set_laser(on); }
  bool is_on() const override { return box_.laser_state().value_or(false); }

 private:
  PsdBox& box_;
};

}  // namespace pointcal::drivers
