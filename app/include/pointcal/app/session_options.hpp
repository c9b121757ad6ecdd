#pragma once
/// The session's options from a `session:` section (datasets/session_plan.hpp),
/// the same for `pointcal simulate` (a scenario) and `pointcal run` (a cell
/// file): its view joints, poses per target, distance, roll and cone ranges
/// and fine tolerance on top of servo's defaults, the hardware's noise, and
/// its planner (session.planner: "observability" chooses the poses by the
/// identification Jacobian, servo/observability_planner.hpp; "spread" is
/// servo's farthest-point spread; absent: the default of docs/PROTOCOLS.md).

#include "pointcal/datasets/session_plan.hpp"
#include "pointcal/servo/session.hpp"

namespace pointcal::app {

/// session.planner when the file does not say (docs/PROTOCOLS.md).
inline constexpr const char* kDefaultPlanner = "observability";

servo::SessionOptions session_options_from_plan(const datasets::SessionPlan& plan, const records::HardwareNoise& noise);

}  // namespace pointcal::app
