#pragma once
/// k-fold validation: each record's residual predicted by a calibration that
/// never saw it, so the report never passes calibration data off as a test.

#include <optional>
#include <vector>

#include "pointcal/solver/calibration.hpp"

namespace pointcal::solver {

struct HeldOutRecord {
  int record_id = 0;
  int fold = 0;
  std::optional<double> rms_mm;  ///< RMS over the record's PSD coordinates, predicted by the
                                ///< other folds; absent when they could not predict it
  int coordinates = 0;           ///< 2 per lit PSD (0 when not predicted)
  /// Its predicted-minus-read residual whitened by the covariance of that
  /// prediction: its noise (PSD noise plus the joint noise propagated, as the
  /// solver whitens in-sample records) plus the fold fit's parameter
  /// uncertainty propagated (J S J^T): ~ chi-square(coordinates) when the
  /// noise model holds. Absent when not predicted or the fold did not
  /// converge.
  std::optional<double> whitened_chi2;
};

struct CrossValidation {
  int folds = 0;
  std::vector<HeldOutRecord> records;  ///< in the problem's record order
  std::optional<double> held_out_rms_mm;  ///< over every held-out coordinate; absent when none was predicted
  double in_sample_rms_mm = 0.0;       ///< the full calibration's own residual RMS, for comparison
  std::vector<std::string> warnings;   ///< folds that did not converge, records that could not be predicted
  /// The held-out test's statistic and its degrees of freedom
  /// (solver::held_out_test): over the folds, r^T (C + J S J^T)^-1 r of each
  /// fold's held-out records together (C their noise, J S J^T the fold fit's
  /// parameter covariance S propagated; without S, C times
  /// prediction_inflation), and their coordinates.
  double held_out_chi2 = 0.0;
  int held_out_coordinates = 0;
  /// Per fold: how much larger than the noise alone its predictions'
  /// variance is (tr(C^-1 (C + J S J^T)) / rows), in fold order.
  std::vector<double> fold_inflation;
};

/// Splits the records into `folds` interleaved folds (record k into fold
/// k mod folds, so every fold spans the session), calibrates on the others
/// with `options` and predicts the held-out records' PSD readings. Throws
/// std::invalid_argument when folds < 2 or there are fewer records than folds.
CrossValidation cross_validate(const CalibrationProblem& problem, const SolverOptions& options, int folds,
                               double in_sample_rms_mm);

/// The raw residuals (predicted minus read, PSD frames, mm) of each record
/// of `problem` under the estimate in `result`: its offsets, T_base_fixture
/// and, where the result estimated them, the PSD and laser deviations (by
/// their parameter names). Entry k belongs to problem.records[k]; it is
/// nullopt when the record has no lit chain PSD or the estimated beam cannot
/// reach its chain.
std::vector<std::optional<std::vector<PsdResidual>>> evaluate_records(const CalibrationProblem& problem,
                                                                      const CalibrationResult& result);

/// The fallback of cross_validate when a fold fit has no parameter
/// covariance: how much larger than its noise a record the fit `fit` never
/// saw is predicted, on average, from the fit's own uncertainty: n / (n -
/// p_data), n the fit's data coordinates and p_data the trace of the data's
/// part of its hat matrix (each free parameter with a sigma counts 1, less
/// (sigma / prior sigma)^2 where a prior holds it). The mean leverage of a
/// new record of the same design; records of unusual leverage are under- or
/// over-inflated (see docs/VERDICT.md). 1 without data coordinates.
double prediction_inflation(const CalibrationResult& fit);

}  // namespace pointcal::solver
