#include "pointcal/drivers/driver_error.hpp"

namespace pointcal::drivers {

const char* to_string(DriverErrorKind kind) {
  switch (kind) {
    case DriverErrorKind::connection: return "connection";
    case DriverErrorKind::timeout: return "timeout";
    case DriverErrorKind::wrong_mode: return "wrong mode";
    case DriverErrorKind::stale_data: return "stale data";
    case DriverErrorKind::protocol: return "protocol";
    case DriverErrorKind::refused: return "refused";
  }
  return "error";
}

DriverError::DriverError(DriverErrorKind kind, const std::string& device, const std::string& message)
    : std::runtime_error(device + ": " + to_string(kind) + ": " + message), kind_(kind), device_(device) {}

}  // namespace pointcal::drivers
