#pragma once
// Shared pieces of the drivers' loopback tests: two simulated cells from the
// same scenario and seed (one driven in process, one through the network
// peers), and a small PSD array with known readings.
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "pointcal/drivers/driver_error.hpp"
#include "pointcal/servo/devices.hpp"
#include "pointcal/sim/scenario.hpp"
#include "pointcal/sim/world.hpp"

namespace pointcal::test {

inline sim::Scenario default_scenario() {
  return sim::load_scenario(std::string(POINTCAL_SOURCE_DIR) + "/data/scenarios/irb120-dual-psd.yaml");
}

inline std::unique_ptr<sim::World> default_world() { return sim::make_world(default_scenario()); }

/// Readings that change on every read in a known way: PSD1 lit at
/// (0.001 k, -0.002 k) with intensity 0.5, PSD2 dark on odd reads.
struct CountingPsds final : servo::PsdArray {
  int reads = 0;
  std::map<std::string, std::optional<records::PsdReading>> read() override {
    ++reads;
    std::map<std::string, std::optional<records::PsdReading>> out;
    out["PSD1"] = records::PsdReading{0.001 * reads, -0.002 * reads, 0.5};
    if (reads % 2 == 0) {
      out["PSD2"] = records::PsdReading{0.1, 0.2, 0.25};
    } else {
      out["PSD2"] = std::nullopt;
    }
    return out;
  }
};

/// Runs `f`, which must throw a DriverError of `kind` naming `device` and
/// containing `fragment` (one clear error naming what and where).
inline void expect_driver_error(const std::function<void()>& f, drivers::DriverErrorKind kind,
                                const std::string& device, const std::string& fragment) {
  try {
    f();
    ADD_FAILURE() << "no error (expected " << drivers::to_string(kind) << ")";
  } catch (const drivers::DriverError& e) {
    EXPECT_EQ(e.kind(), kind) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(device), std::string::npos) << e.what();
  }
}

}  // namespace pointcal::test
