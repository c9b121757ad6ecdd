#pragma once
/// The one exception the drivers throw: what failed (its kind), on which
/// device and address, and why, in one line. A session catches it, stops the
/// robot safely and keeps what it has recorded.

#include <stdexcept>
#include <string>

namespace pointcal::drivers {

enum class DriverErrorKind {
  connection,  ///< cannot connect, connection refused, lost or closed by the peer
  timeout,     ///< the peer did not answer (or the robot did not settle) in time
  wrong_mode,  ///< the controller is not in a state that accepts motion (motors off, EGM not running, ...)
  stale_data,  ///< data keeps arriving but is not new (a frozen sensor, a repeating relay)
  protocol,    ///< a malformed or unexpected message
  refused,     ///< the request itself is not allowed (joint limit, step limit, bad argument)
};

/// "timeout", "connection", ... as used in messages.
const char* to_string(DriverErrorKind kind);

class DriverError : public std::runtime_error {
 public:
  /// what() is "<device>: <kind>: <message>", e.g.
  /// "EGM robot 127.0.0.1:6510: timeout: no message from the controller for 0.5 s".
  DriverError(DriverErrorKind kind, const std::string& device, const std::string& message);

  DriverErrorKind kind() const noexcept { return kind_; }
  const std::string& device() const noexcept { return device_; }

 private:
  DriverErrorKind kind_;
  std::string device_;
};

}  // namespace pointcal::drivers
