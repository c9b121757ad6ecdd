#pragma once
/// Faults a session meets and survives: what a device may signal (a refused
/// command, a lost frame), what the session detects on its own (an arm that
/// stopped short, a PSD that dropped out or spiked for one reading, a tag
/// the model says is in view but is not seen, a tag refused by the pose fit,
/// no single laser spot), and the log in which each one is noted with the
/// pose it happened in (the kinds and the event are the data's:
/// records/fault_event.hpp). Every fault ends up in its pose's record
/// (`alignment.faults`, an optional extension of CONTRACT.md §5) and in the
/// session summary.

#include <algorithm>
#include <cstddef>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "pointcal/records/fault_event.hpp"

namespace pointcal::servo {

/// A device's transient refusal: the command had no effect (the arm did not
/// move, no frame was taken) and may be retried. Any other exception from a
/// device is a failure that ends the session.
class DeviceRefusal : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Faults noted during a session, in order; the session takes those of each
/// pose when it ends.
class FaultLog {
 public:
  void note(std::string kind, std::string message) { events_.push_back({std::move(kind), std::move(message)}); }
  /// Index of the next event; events from a mark on are since(mark).
  std::size_t mark() const { return events_.size(); }
  std::vector<records::FaultEvent> since(std::size_t mark) const {
    return {events_.begin() + static_cast<std::ptrdiff_t>(std::min(mark, events_.size())), events_.end()};
  }
  const std::vector<records::FaultEvent>& events() const { return events_; }

 private:
  std::vector<records::FaultEvent> events_;
};

/// Optional, on a device (found by dynamic_cast, like MotionCounter): told
/// when the session starts a planned pose. The simulator draws each pose's
/// noise and faults from a stream of its own, so a resumed session meets
/// the same draws at a pose as an uninterrupted one.
class PoseListener {
 public:
  virtual ~PoseListener() = default;
  virtual void pose_started(int pose_index) = 0;
};

}  // namespace pointcal::servo
