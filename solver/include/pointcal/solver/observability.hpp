#pragma once
/// What a set of poses will determine before they are taken (issue 8): the
/// linearised covariance of the full model (calibrate's parameters, noise
/// model and priors) at zero offsets, the fixture estimate and the drawn
/// geometry, and a greedy choice of poses from candidates that maximises
/// the information about the offsets with the nuisance parameters (fixture
/// pose, laser mount, PSD geometry) marginalised. With
/// SolverOptions::full_model the joint origins' errors are estimated too:
/// the ones the poses cannot determine are held as calibrate holds them (the
/// same ordered QR, link_errors.hpp) and named, and the choice maximises the
/// information about the offsets and the kept origin errors together.
///
/// Records stand for poses: joints = the planned readings, PSD readings of
/// the target's chain (0, 0 for an aligned pose). Units mm and rad; joints
/// 0-based here, 1-based in labels (delta_1 ...).

#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pointcal/solver/calibration.hpp"

namespace pointcal::solver {

struct PredictedUncertainty {
  std::vector<std::string> labels;    ///< the free parameters (gauges removed), label order as calibrate's
  Eigen::MatrixXd covariance;         ///< of `labels`, rad and mm
  std::vector<std::optional<double>> offset_sigma_rad;  ///< per joint; nullopt: gauge or held fixed
  std::vector<std::string> gauges;    ///< offsets the records cannot tell from other parameters
  /// `--model full`: the origin errors the records cannot determine, each
  /// "name (null direction ...)"; the rest are in `labels`.
  std::vector<std::string> held;
  double condition_number = 0.0;      ///< of the column-scaled whitened Jacobian (records and priors)
};

/// The poses' information does not determine every free parameter (beyond
/// the gauges): nothing can be predicted or ranked.
struct SingularInformation : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The covariance calibrate would report for `problem.records` with
/// `options` (same free blocks, priors, whitening, gauge rule), linearised
/// at zero offsets and problem.T_base_fixture_guess. Throws
/// std::invalid_argument without a fixture guess or for bad records (as
/// calibrate), SingularInformation when the information is singular.
PredictedUncertainty predict_uncertainty(const CalibrationProblem& problem, const SolverOptions& options = {});

struct ObservabilitySelection {
  std::vector<int> chosen;            ///< indices into the candidates, in the order picked
  PredictedUncertainty predicted;     ///< of the chosen records
};

/// Greedy D-optimal choice: `per_target[target id]` records of each target
/// from `candidates.records` (targets not listed: none), each step adding
/// the candidate that most increases log det of the offsets' marginal
/// information (the Schur complement of the nuisance block, priors
/// included). Gauges are found from all candidates first and left out.
/// Fewer candidates than asked: all of them. Throws as predict_uncertainty.
ObservabilitySelection select_by_observability(const CalibrationProblem& candidates,
                                               const std::map<std::string, int>& per_target,
                                               const SolverOptions& options = {});

}  // namespace pointcal::solver
