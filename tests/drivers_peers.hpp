#pragma once
// Shared pieces of the drivers' loopback tests: two simulated cells from the
// same scenario and seed (one driven in process, one through the network
// peers), and a small PSD array with known readings.
#include <map>
#include <memory>
#include <optional>
#include <string>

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
  std::map<std::string, std::optional<servo::PsdReading>> read() override {
    ++reads;
    std::map<std::string, std::optional<servo::PsdReading>> out;
    out["PSD1"] = servo::PsdReading{0.001 * reads, -0.002 * reads, 0.5};
    if (reads % 2 == 0) {
      out["PSD2"] = servo::PsdReading{0.1, 0.2, 0.25};
    } else {
      out["PSD2"] = std::nullopt;
    }
    return out;
  }
};

}  // namespace pointcal::test
