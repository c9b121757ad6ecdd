#pragma once
/// Records aligned on the simulator's truth, without running the servo (the
/// Monte Carlo's default, monte_carlo.hpp): what the closed-loop session
/// would record for a plan, in a fraction of its time.
///
/// Each planned pose is put exactly on its target's true ideal line (true
/// laser mount, true arm with its true offsets, true fixture and PSD frames)
/// by inverse kinematics on the planned joints' branch, then moved by the
/// minimum-norm joint change that puts the noiseless crossings at a point
/// drawn uniformly within the fine tolerance (the residual the fine servo
/// stops at), then read through sim::World: the joint scatter, encoder and
/// PSD quantisation, PSD noise and the optics (reflections, housings) are
/// the simulator's own. Units mm and rad.

#include <cstdint>
#include <string>
#include <vector>

#include "pointcal/records/record.hpp"
#include "pointcal/servo/pose_planner.hpp"
#include "pointcal/servo/session.hpp"
#include "pointcal/sim/world.hpp"

namespace pointcal::validation {

/// The records of `plan` in `world` (ids 0, 1, ... in plan order). A pose
/// the true arm cannot reach on the planned branch within its limits, or
/// whose read leaves a chain PSD dark, gives no record (the servo would not
/// record it either); `skipped` then says how many of each, else it is left
/// as it was. The residuals are drawn from `seed` alone.
std::vector<records::Record> truth_aligned_records(sim::World& world, const servo::PosePlan& plan,
                                                 const servo::SessionOptions& session, std::uint64_t seed,
                                                 std::string& skipped);

}  // namespace pointcal::validation
