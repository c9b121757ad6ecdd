#pragma once
/// The simulated session shared by `pointcal simulate` and `pointcal demo`:
/// a scenario in, a contract dataset out (with the simulator's ground truth),
/// recorded pose by pose as the session aligns.

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <optional>

#include "pointcal/datasets/dataset.hpp"
#include "pointcal/servo/session.hpp"
#include "pointcal/sim/scenario.hpp"

namespace pointcal::app {

struct SimulationJobOptions {
  bool save_images = false;              ///< keep the frames (contract `frames:`) and record images
  bool overwrite = false;                ///< replace an existing dataset.yaml in the output directory
  servo::ProgressCallback progress;      ///< one call per pose stage
  /// Continue the interrupted session already in out_dir (same scenario and
  /// seed): the planned poses it recorded are skipped, the others run.
  bool resume = false;
};

struct SimulationJob {
  servo::SessionSummary summary;
  std::filesystem::path dataset_dir;
  int records = 0;                       ///< in the dataset, earlier ones (resume) included
  int records_before = 0;                ///< already there when resumed
  std::map<std::string, int> injected_faults;  ///< what the simulated hardware injected (sim::World)
};

/// A dataset's header from a scenario: what the pipeline is told (robot,
/// laser, camera, fixture) and the hardware's noise; no records, no truth.
datasets::Dataset dataset_header_of(const sim::Scenario& scenario);

/// The session's options from a scenario: its view joints, poses per target,
/// distance and roll ranges, on top of servo's defaults, and its planner
/// (session.planner: "observability" chooses the poses by the identification
/// Jacobian, servo/observability_planner.hpp; "spread" is servo's farthest-point
/// spread; absent: the default of docs/PROTOCOLS.md).
servo::SessionOptions session_options_from_scenario(const sim::Scenario& scenario);

/// Runs the closed-loop session of `scenario` against its simulated world
/// and records out_dir/dataset.yaml (ground truth included). Throws when the
/// output cannot be written or the fixture is never found; poses that fail
/// are in the summary and the dataset keeps every pose that aligned.
/// With the scenario's sim.per_pose_streams each planned pose draws its noise
/// and faults from its own stream, so with `resume` the poses still to do
/// meet the draws they would have met without the interruption; the
/// session's state (the model refined at each pose) still differs.
/// A resumed dataset must hold the same scenario's truth (else an error).
SimulationJob run_simulation_job(const sim::Scenario& scenario, const std::filesystem::path& out_dir,
                                 const SimulationJobOptions& options);

}  // namespace pointcal::app
