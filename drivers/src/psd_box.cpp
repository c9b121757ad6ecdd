#include "pointcal/drivers/psd_box.hpp"

#include <cmath>
#include <stdexcept>

#include "pointcal/drivers/driver_error.hpp"
#include "pointcal/drivers/line_protocol.hpp"

namespace pointcal::drivers {
namespace {

using Clock = std::chrono::steady_clock;

Clock::duration dur(double s) { return std::chrono::duration_cast<Clock::duration>(Seconds(s)); }

}  // namespace

PsdBox::PsdBox(std::vector<std::string> psd_ids, PsdBoxOptions options)
    : ids_(std::move(psd_ids)),
      options_(options),
      name_(std::string("PSD box ") + (options.transport == Transport::udp ? "UDP " : "TCP ") + options.box.to_string()) {
  if (ids_.empty()) throw std::invalid_argument(name_ + ": no PSD ids");
  if (!(options_.timeout_s > 0) || !(options_.stale_after_s > 0) || options_.fresh_samples < 1) {
    throw std::invalid_argument(name_ + ": timeout_s and stale_after_s must be > 0, fresh_samples >= 1");
  }
  for (const auto& id : ids_) tracks_[id];
  if (options_.transport == Transport::udp) {
    udp_.emplace(options_.local, name_);
  } else {
    tcp_.emplace(TcpStream::connect(options_.box, Seconds(options_.timeout_s), name_));
  }
  send_line("subscribe pointcal-psd 1");
  last_rx_any_ = Clock::now();
  thread_ = std::thread([this] { run(); });
}

PsdBox::~PsdBox() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  thread_.join();
}

void PsdBox::send_line(const std::string& text) {
  std::lock_guard lock(send_mutex_);
  if (udp_) {
    udp_->send_to(text + "\n", options_.box);
  } else {
    tcp_->send(text + "\n");
  }
}

void PsdBox::run() {
  auto next_subscribe = Clock::now() + dur(options_.subscribe_interval_s);
  while (true) {
    {
      std::lock_guard lock(mutex_);
      if (stop_) return;
    }
    try {
      if (udp_) {
        if (Clock::now() >= next_subscribe) {
          send_line("subscribe pointcal-psd 1");
          next_subscribe = Clock::now() + dur(options_.subscribe_interval_s);
        }
        const auto datagram = udp_->receive(Seconds(0.02));
        if (datagram) {
          for (const auto& one : line::split_lines(*datagram)) take_line(one);
        }
      } else {
        const auto one = tcp_->read_line(Seconds(0.02));
        if (one && !one->empty()) take_line(*one);
      }
    } catch (const DriverError&) {
      std::lock_guard lock(mutex_);
      if (!error_) error_ = std::current_exception();
      changed_.notify_all();
      if (tcp_ && !tcp_->is_open()) return;  // a closed stream stays closed
    }
    std::lock_guard lock(mutex_);
    changed_.notify_all();
  }
}

void PsdBox::take_line(const std::string& text) {
  const auto w = line::split(text);
  const auto now = Clock::now();
  if (w.empty()) return;
  std::lock_guard lock(mutex_);
  last_rx_any_ = now;
  if (w[0] == "hello") return;
  if (w[0] == "laser" && w.size() == 2 && (w[1] == "on" || w[1] == "off")) {
    laser_ = (w[1] == "on");
    ++laser_reports_;
    return;
  }
  if (w[0] != "psd" || !(w.size() == 5 || w.size() == 7) || (w.size() == 5 && w[4] != "dark")) {
    throw DriverError(DriverErrorKind::protocol, name_, "not a psd-box line: '" + text + "'");
  }
  auto it = tracks_.find(w[1]);
  if (it == tracks_.end()) {
    throw DriverError(DriverErrorKind::protocol, name_, "the box streams PSD '" + w[1] +
                                                            "', which the fixture does not have");
  }
  const std::string what = "PSD " + w[1];
  PsdSample s;
  s.seq = line::to_uint(w[2], name_, what + " seq");
  s.box_time_s = line::to_double(w[3], name_, what + " time");
  if (w.size() == 7) {
    records::PsdReading r;
    r.x_mm = line::to_double(w[4], name_, what + " x");
    r.y_mm = line::to_double(w[5], name_, what + " y");
    r.intensity = line::to_double(w[6], name_, what + " intensity");
    s.reading = r;
  }
  Track& t = it->second;
  if (!t.seen || s.box_time_s > t.sample.box_time_s) {
    ++t.advances;
    t.last_advance = now;
  }
  t.seen = true;
  t.sample = s;
  t.last_rx = now;
}

void PsdBox::check_locked(Clock::time_point started) const {
  if (error_) std::rethrow_exception(error_);
  const auto now = Clock::now();
  const double since_any = Seconds(now - std::max(last_rx_any_, started)).count();
  if (since_any > options_.timeout_s) {
    throw DriverError(DriverErrorKind::timeout, name_, "nothing from the box for " + line::format(since_any) +
                                                           " s (link lost or box off)");
  }
  for (const auto& [id, t] : tracks_) {
    const double since = Seconds(now - std::max(t.seen ? t.last_rx : started, started)).count();
    if (since > options_.timeout_s) {
      throw DriverError(DriverErrorKind::timeout, name_, "no sample of PSD " + id + " for " + line::format(since) + " s");
    }
    if (t.seen && Seconds(now - t.last_advance).count() > options_.stale_after_s &&
        Seconds(now - t.last_rx).count() < options_.stale_after_s) {
      throw DriverError(DriverErrorKind::stale_data, name_,
                        "PSD " + id + ": samples keep arriving but its time stamp has stayed at " +
                            line::format(t.sample.box_time_s) + " s for " +
                            line::format(Seconds(now - t.last_advance).count()) + " s (box frozen?)");
    }
  }
}

std::map<std::string, std::optional<records::PsdReading>> PsdBox::read() {
  const auto started = Clock::now();
  std::unique_lock lock(mutex_);
  std::map<std::string, long long> wanted;
  for (const auto& [id, t] : tracks_) wanted[id] = t.advances + options_.fresh_samples;
  while (true) {
    check_locked(started);
    bool all = true;
    for (const auto& [id, t] : tracks_) all = all && t.advances >= wanted[id];
    if (all) break;
    changed_.wait_for(lock, std::chrono::milliseconds(10));
  }
  std::map<std::string, std::optional<records::PsdReading>> out;
  for (const auto& [id, t] : tracks_) out[id] = t.sample.reading;
  return out;
}

std::map<std::string, PsdSample> PsdBox::latest() {
  const auto started = Clock::now();
  std::unique_lock lock(mutex_);
  while (true) {
    check_locked(started);
    bool all = true;
    for (const auto& [id, t] : tracks_) all = all && t.seen;
    if (all) break;
    changed_.wait_for(lock, std::chrono::milliseconds(10));
  }
  std::map<std::string, PsdSample> out;
  for (const auto& [id, t] : tracks_) out[id] = t.sample;
  return out;
}

void PsdBox::set_laser(bool on) {
  long long before;
  {
    std::lock_guard lock(mutex_);
    before = laser_reports_;
  }
  send_line(on ? "laser on" : "laser off");
  const auto started = Clock::now();
  std::unique_lock lock(mutex_);
  // Two reports after the command: the first may have been sent before the box saw it.
  while (!(laser_reports_ >= before + 2 && laser_ == on)) {
    if (error_) std::rethrow_exception(error_);
    if (Seconds(Clock::now() - started).count() > options_.timeout_s) {
      throw DriverError(DriverErrorKind::timeout, name_, std::string("the box did not report the laser ") +
                                                             (on ? "on" : "off") + " within " +
                                                             line::format(options_.timeout_s) + " s");
    }
    changed_.wait_for(lock, std::chrono::milliseconds(10));
  }
}

std::optional<bool> PsdBox::laser_state() const {
  std::lock_guard lock(mutex_);
  return laser_;
}

}  // namespace pointcal::drivers
