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
};

struct CrossValidation {
  int folds = 0;
  std::vector<HeldOutRecord> records;  ///< in the problem's record order
  std::optional<double> held_out_rms_mm;  ///< over every held-out coordinate; absent when none was predicted
  double in_sample_rms_mm = 0.0;       ///< the full calibration's own residual RMS, for comparison
  std::vector<std::string> warnings;   ///< folds that did not converge, records that could not be predicted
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

}  // namespace pointcal::solver
