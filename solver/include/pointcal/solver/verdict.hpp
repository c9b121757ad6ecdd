#pragma once
/// The verdict on a calibration (issue 15): the fit tested against its noise
/// model, records that do not belong set aside and named, and, when the data
/// do not support the result, a rejection with a diagnosis in words a cell
/// engineer can act on. An offset with a tight sigma that is wrong makes a
/// real robot worse; a rejected result is never handed over as a calibration.
///
/// The tests, at the documented levels of VerdictOptions:
/// - the whole fit: chi2 (data and priors) against chi-square(dof); a
///   p-value below `fit_p_min` rejects;
/// - each record: its whitened residual |W r|^2 against chi-square(k), k its
///   coordinates (2 per lit PSD); below `record_p_min / records` (Bonferroni:
///   the family-wise false-alarm rate over the dataset is at most
///   record_p_min) it is an outlier. Outliers are found at a robust (Cauchy)
///   solution, where a gross record cannot drag the others, set aside, and
///   the plain solve is repeated without them; more than `max_outlier_share`
///   of the records set aside rejects.
/// - records held out of the fit (k-fold cross-validation, run by the
///   calibrate job): their predicted-minus-read residuals whitened by the
///   noise model and the fold fit's parameter covariance, summed against
///   chi-square(their coordinates); a p-value below `fit_p_min` rejects a
///   fit that was otherwise accepted (judge_held_out).

#include <string>
#include <vector>

#include <optional>
#include <set>

#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/cross_validation.hpp"

namespace pointcal::solver {

struct VerdictOptions {
  double fit_p_min = 1e-4;          ///< the whole fit's chi-square p-value below this rejects
  double record_p_min = 1e-3;       ///< family-wise level of the per-record outlier test
  double max_outlier_share = 0.10;  ///< more records than this share set aside rejects
  int max_outlier_rounds = 4;       ///< set aside, re-solve, test again: at most this often
  bool diagnose = true;             ///< on rejection, try the alternative models (a few more solves)
};

/// A record set aside: its id and why, in words.
struct SetAside {
  int record_id = 0;
  std::string reason;
};

/// One explanation of a misfit that was tried: a model the data might
/// support (a PSD or the laser mount not as drawn, the fixture moved, ...).
struct Hypothesis {
  std::string cause;        ///< what would be wrong, e.g. "PSD1 is not as drawn"
  std::string finding;      ///< the sentence for the engineer, with the sizes found
  double p_value = 0.0;     ///< the fit's chi-square p-value under this model
  double reduced_chi2 = 0;  ///< chi2 / dof under this model
  bool explains = false;    ///< p_value >= the fit level
};

struct Verdict {
  bool accepted = false;
  std::string rejection;                 ///< empty when accepted
  double p_value = 0.0;                  ///< the final fit's chi-square p-value
  std::vector<SetAside> outliers;        ///< in record order
  std::vector<std::string> diagnosis;    ///< most likely causes first (rejected results)
  std::vector<Hypothesis> hypotheses;    ///< every alternative model tried, best first
  std::vector<std::string> notes;        ///< what was checked, for the report
  std::optional<double> held_out_p_value;  ///< the held-out test's p-value, when cross-validation ran
};

struct CheckedCalibration {
  CalibrationResult result;  ///< the final solve (without the outliers)
  Verdict verdict;
};

/// Solves, sets aside the records that do not belong, and judges the fit.
/// A result that did not converge is rejected (with Ceres' reason). Throws
/// what `calibrate` throws for misuse.
CheckedCalibration calibrate_with_verdict(const CalibrationProblem& problem, const SolverOptions& options = {},
                                          const VerdictOptions& verdict_options = {});

/// The chi-square p-value of a fit (data and priors against dof); 1 when dof <= 0.
double fit_p_value(const CalibrationResult& result);

/// The p-value of one record's whitened residual against chi-square(2 x lit PSDs).
double record_p_value(const RecordResidual& record);

/// The most records that may be set aside (max_outlier_share of `records`,
/// rounded down) before the misfit counts as systematic.
std::size_t outlier_limit(const VerdictOptions& options, std::size_t records);

/// `problem` without the records whose ids are in `record_ids` (the order of
/// the others kept).
CalibrationProblem without_records(const CalibrationProblem& problem, const std::set<int>& record_ids);
/// `problem` without the records the verdict set aside.
CalibrationProblem without_records(const CalibrationProblem& problem, const std::vector<SetAside>& set_aside);

/// The held-out test of a cross-validation: the sum of its records'
/// whitened_chi2 against chi-square(their coordinates).
struct HeldOutTest {
  double chi2 = 0.0;
  int dof = 0;              ///< held-out coordinates predicted
  double p_value = 1.0;     ///< 1 when dof is 0
  double ratio = 1.0;       ///< sqrt(chi2 / dof): how many times the noise model the predictions miss by
  double mean_inflation = 1.0;  ///< the folds' fold_inflation (prediction variance / noise), averaged
};
HeldOutTest held_out_test(const CrossValidation& validation);

/// Applies the held-out test to `verdict` (the job's, after cross_validate
/// on the records it used): records its p-value and a note, and rejects an
/// accepted verdict whose held-out p-value is below options.fit_p_min, with a
/// sentence the cell engineer can act on. A verdict already rejected keeps
/// its rejection. No predicted coordinate: a note only.
void judge_held_out(const CrossValidation& validation, const VerdictOptions& options, Verdict& verdict);

}  // namespace pointcal::solver
