#pragma once
/// The Monte Carlo check of the reported sigma (`pointcal montecarlo`, issue
/// 8): N independent simulated calibrations of one scenario, each with new
/// noise, new true offsets, a new fixture placement and new PSD
/// manufacturing errors, each solved as `pointcal calibrate` solves (the
/// TrialSetup the command layer gives: app::monte_carlo_setup). Per joint:
/// the mean and standard deviation of error / reported sigma, the share of
/// trials whose truth lies in the reported 95 % interval and the RMS error,
/// over the trials in which the joint was identified.
///
/// A trial's records come either from the closed-loop session against the
/// simulator (`session = true`, minutes per trial) or, by default, from the
/// simulator's truth (truth_aligned.hpp): the planner's poses (planned on a
/// vision-like fixture estimate) put exactly on each target's true ideal
/// line, moved off it by the alignment residual the fine servo leaves, and
/// read through sim::World.
///
/// Trial t uses the seed trial_seed(seed, t) and nothing else, so results do
/// not depend on how many threads run them.
///
/// Units mm and rad; joints 0-based here, 1-based in files and messages.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/datasets/yaml_node.hpp"
#include "pointcal/records/record.hpp"
#include "pointcal/sim/scenario.hpp"
#include "pointcal/servo/session.hpp"
#include "pointcal/solver/calibration.hpp"

namespace pointcal::validation {

/// How each trial's world is drawn: the scenario's optional `montecarlo:`
/// section (data/scenarios/README.md); defaults below.
struct MonteCarloRanges {
  /// True offsets uniform in [-this, this] per joint (rad); absent: the
  /// largest |truth.joint_offsets| of the scenario (at least 1e-3).
  std::optional<double> offset_range_rad;
  double fixture_translation_mm = 20.0;  ///< truth.T_base_fixture moved uniformly +-this along each base axis
  double fixture_yaw_rad = 0.1;          ///< ... turned uniformly +-this about base z
  double fixture_tilt_rad = 0.02;        ///< ... and +-this about base x and y
  double estimate_translation_mm = 1.0;  ///< 1-sigma per axis of the fixture estimate the session starts from
  double estimate_rotation_rad = 0.005;  ///< 1-sigma per axis of its rotation error
  /// true: each trial's real PSD frames (centre in plane, tilt about x and
  /// y) and laser mount (origin across the beam, direction) are drawn from
  /// N(0, tolerance) of the files, the priors the solver is told, where a
  /// tolerance is given; false: the scenario's truth.laser and truth.psds
  /// (or the simulator's uniform manufacturing draw, sim.psd_*_error).
  bool geometry_from_tolerances = true;
};

/// Reads the optional `montecarlo:` section of a scenario document (its
/// root). Errors are datasets::FileError naming the file and key.
MonteCarloRanges read_monte_carlo_ranges(const datasets::YamlNode& root);

struct MonteCarloOptions {
  int trials = 100;
  int jobs = 1;                 ///< threads; the result does not depend on it
  std::uint64_t seed = 1;
  bool session = false;         ///< full closed-loop servo session per trial instead of truth-aligned records
  MonteCarloRanges ranges;
};

/// How every trial is recorded and solved: the choices of the command layer
/// for the scenario (app::monte_carlo_setup gives `pointcal calibrate`'s).
/// No defaults: a trial solved with other options than the command's would
/// check another model's sigma.
struct TrialSetup {
  servo::SessionOptions session;  ///< the session the scenario asks for (planner, ranges, fine tolerance)
  solver::SolverOptions solver;   ///< the model and the solve
  /// `--model full` (solver.full_model): the priors of the joint origin
  /// errors (CalibrationProblem::link_tolerance_mm / _rad).
  std::optional<double> link_tolerance_mm, link_tolerance_rad;
};

/// The problem a trial solves: the nominal cell the pipeline is told (the
/// scenario's robot, laser and fixture), its noise, `records`, and the
/// setup's link priors under the full model. The same problem
/// app::problem_from_dataset builds from the dataset `pointcal simulate`
/// writes (a test checks it).
solver::CalibrationProblem trial_problem(const sim::Scenario& scenario, const TrialSetup& setup,
                                         std::vector<records::Record> records);

/// The seed of trial `trial` (0-based) of a run seeded with `seed`.
std::uint64_t trial_seed(std::uint64_t seed, int trial);

/// One simulated calibration.
struct TrialResult {
  int trial = 0;
  std::uint64_t seed = 0;
  bool solved = false;                 ///< converged; otherwise `failure` says why
  std::string failure;
  int planned = 0, records = 0;        ///< poses planned, records the solver got
  Eigen::VectorXd true_offsets_rad;
  Eigen::VectorXd offsets_rad;
  std::vector<std::optional<double>> sigma_rad;
  std::vector<bool> identifiable;
  double reduced_chi2 = 0.0;
  bool accepted = false;               ///< the verdict (docs/VERDICT.md): a clean trial is rejected ~1e-4 of the time
  int set_aside = 0;                   ///< records the verdict set aside
  std::string rejection;               ///< why, when rejected
};

/// What errors over their reported sigma, z = (estimate - truth) / sigma,
/// say of the sigma: honest sigma give mean 0, std and rms 1, 95 % within
/// 1.96 and 99.73 % within 3. The one summary the Monte Carlo command and the
/// tests' Monte Carlo loops judge sigma by.
struct SigmaCheck {
  int count = 0;
  double mean = 0.0;
  double std = 0.0;          ///< sample standard deviation (n - 1)
  double rms = 0.0;          ///< sqrt(mean of z^2)
  double coverage_95 = 0.0;  ///< share with |z| <= 1.959964
  double within_3 = 0.0;     ///< share with |z| < 3
  double largest = 0.0;      ///< the largest |z|
};

/// Throws std::invalid_argument naming the entry for a non-finite z. Empty: zeros.
SigmaCheck sigma_check(const std::vector<double>& z);

/// The statistics of one joint over the trials in which it was identified.
struct JointStatistics {
  int joint = 1;                       ///< 1-based
  bool identifiable = false;           ///< identified in every solved trial
  int trials_identified = 0;
  double error_over_sigma_mean = 0.0;
  double error_over_sigma_std = 0.0;   ///< sample standard deviation (n - 1)
  double coverage_95 = 0.0;            ///< share with |error| <= 1.959964 sigma
  double rms_error_rad = 0.0;
  double rms_sigma_rad = 0.0;          ///< RMS of the reported sigma, to compare with rms_error_rad
  std::vector<double> error_over_sigma;  ///< per identified trial, for the histogram
};

/// Statistics from paired errors (estimate - truth, rad) and reported sigmas
/// (> 0). Throws std::invalid_argument for different sizes, a sigma <= 0 or
/// a non-finite number. Empty input: zeros.
JointStatistics joint_statistics(int joint, const std::vector<double>& errors_rad, const std::vector<double>& sigmas_rad);

struct MonteCarloSummary {
  std::string scenario;
  MonteCarloOptions options;
  std::vector<TrialResult> trials;     ///< in trial order
  int solved = 0;
  int accepted = 0;                    ///< solved trials the verdict accepted (the statistics cover every solved one)
  std::vector<JointStatistics> joints;
};

using TrialCallback = std::function<void(const TrialResult&, int done, int total)>;

/// Runs one trial. Never throws for a trial that goes wrong numerically (its
/// failure is in the result); throws std::invalid_argument for a scenario
/// that cannot be simulated at all.
TrialResult run_trial(const sim::Scenario& scenario, const TrialSetup& setup, const MonteCarloOptions& options,
                      int trial);

/// Runs options.trials trials on options.jobs threads and summarises them.
/// Throws std::invalid_argument for trials < 1 or jobs < 1.
MonteCarloSummary run_monte_carlo(const sim::Scenario& scenario, const TrialSetup& setup,
                                  const MonteCarloOptions& options, const TrialCallback& progress = {});

}  // namespace pointcal::validation
