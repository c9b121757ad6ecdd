#pragma once
/// `pointcal montecarlo`'s side of the Monte Carlo (the runs themselves are
/// validation/monte_carlo.hpp): the trials' setup as `pointcal simulate` and
/// `pointcal calibrate` would record and solve the scenario, and the files
/// the command writes.

#include <string>

#include "pointcal/app/calibration_job.hpp"
#include "pointcal/sim/scenario.hpp"
#include "pointcal/validation/monte_carlo.hpp"

namespace pointcal::app {

/// The session that the scenario's `session:` section asks for
/// (session_options_from_scenario) and the solve of `pointcal calibrate`
/// with `job`'s options (by default its own: default_job_solver_options,
/// the link priors of --model full).
validation::TrialSetup monte_carlo_setup(const sim::Scenario& scenario, const CalibrationJobOptions& job = {});

/// DIR/montecarlo.yaml's text: trials, solved, joints: [{joint, identifiable,
/// error_over_sigma_mean, error_over_sigma_std, coverage_95, rms_error_rad, ...}].
std::string monte_carlo_yaml(const validation::MonteCarloSummary& summary);
/// A self-contained page: the table and a histogram of error/sigma per joint.
std::string monte_carlo_html(const validation::MonteCarloSummary& summary);

}  // namespace pointcal::app
