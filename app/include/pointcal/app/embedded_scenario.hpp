#pragma once
/// The default scenario (data/scenarios/irb120-dual-psd.yaml) compiled into
/// the binary: what `pointcal demo` runs.

namespace pointcal::app {

/// A name for messages: which scenario this is.
const char* embedded_scenario_name();
/// The scenario file's text (CONTRACT.md §8).
const char* embedded_scenario_yaml();

}  // namespace pointcal::app
