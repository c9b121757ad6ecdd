#include "pointcal/drivers/peers/psd_box_server.hpp"

#include <chrono>

#include "pointcal/drivers/driver_error.hpp"
#include "pointcal/drivers/line_protocol.hpp"

namespace pointcal::drivers::peers {
namespace {

using Clock = std::chrono::steady_clock;

}  // namespace

PsdBoxServer::PsdBoxServer(servo::PsdArray& psds, servo::Laser* laser, PsdBoxServerOptions options)
    : psds_(psds), laser_(laser), options_(options) {
  if (options_.transport == Transport::udp) {
    udp_.emplace(options_.local, "PSD box server");
  } else {
    listener_.emplace(options_.local, "PSD box server");
  }
  thread_ = std::thread([this] { run(); });
}

PsdBoxServer::~PsdBoxServer() {
  stop_ = true;
  thread_.join();
}

Endpoint PsdBoxServer::local_endpoint() const { return udp_ ? udp_->local_endpoint() : listener_->local_endpoint(); }

std::string PsdBoxServer::frame_text(double box_time_s) {
  const auto sample = [&] {
    if (options_.device_mutex) {
      std::lock_guard lock(*options_.device_mutex);
      return std::make_pair(psds_.read(), laser_ ? std::optional<bool>(laser_->is_on()) : std::nullopt);
    }
    return std::make_pair(psds_.read(), laser_ ? std::optional<bool>(laser_->is_on()) : std::nullopt);
  }();
  ++frames_;
  ++seq_;
  std::string text;
  for (const auto& [id, reading] : sample.first) {
    text += "psd " + id + " " + std::to_string(seq_) + " " + line::format(box_time_s);
    if (reading) {
      text += " " + line::format(reading->x_mm) + " " + line::format(reading->y_mm) + " " + line::format(reading->intensity);
    } else {
      text += " dark";
    }
    text += "\n";
  }
  if (sample.second) text += std::string("laser ") + (*sample.second ? "on" : "off") + "\n";
  return text;
}

void PsdBoxServer::take_command(const std::string& text, const Endpoint* from) {
  const auto w = line::split(text);
  if (w.empty()) return;
  if (w[0] == "subscribe" && from != nullptr) subscriber_ = *from;
  if (w[0] == "laser" && w.size() == 2 && laser_ != nullptr) {
    const bool on = w[1] == "on";
    if (options_.device_mutex) {
      std::lock_guard lock(*options_.device_mutex);
      laser_->set_on(on);
    } else {
      laser_->set_on(on);
    }
  }
}

void PsdBoxServer::run() {
  const auto start = Clock::now();
  const auto period = std::chrono::duration_cast<Clock::duration>(Seconds(1.0 / options_.rate_hz));
  auto next = start;
  std::optional<TcpStream> client;
  while (!stop_) {
    next += period;
    // Commands until the next frame is due.
    try {
      while (true) {
        const Seconds left = next - Clock::now();
        if (left.count() <= 0) break;
        if (udp_) {
          Endpoint from;
          const auto datagram = udp_->receive(left, &from);
          if (datagram) {
            for (const auto& one : line::split_lines(*datagram)) take_command(one, &from);
          }
        } else if (client) {
          const auto one = client->read_line(left);
          if (one) take_command(*one, nullptr);
        } else {
          client = listener_->accept(left);
          if (client) client->send("hello pointcal-psd 1\n");
        }
      }
    } catch (const DriverError&) {
      client.reset();  // the TCP client went away: accept the next one
    }
    const double box_time_s = Seconds(Clock::now() - start).count();
    std::string frame;
    if (frozen_ && !last_frame_.empty()) {
      // A hung acquisition: the same samples again, only the sequence numbers move.
      ++seq_;
      frame.clear();
      for (const auto& one : line::split_lines(last_frame_)) {
        auto w = line::split(one);
        if (w.size() >= 3 && w[0] == "psd") w[2] = std::to_string(seq_);
        std::string rebuilt;
        for (const auto& word : w) rebuilt += (rebuilt.empty() ? "" : " ") + word;
        frame += rebuilt + "\n";
      }
    } else {
      frame = frame_text(box_time_s);
      last_frame_ = frame;
    }
    if (silent_) continue;
    try {
      if (udp_ && subscriber_) udp_->send_to(frame, *subscriber_);
      if (client) client->send(frame);
    } catch (const DriverError&) {
      client.reset();
    }
  }
}

}  // namespace pointcal::drivers::peers
