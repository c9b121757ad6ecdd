#pragma once
// What verdict.cpp and diagnosis.cpp share.
#include <map>
#include <set>
#include <string>
#include <vector>

#include "pointcal/solver/verdict.hpp"

namespace pointcal::solver::detail {

std::string format_p(double p);                       ///< "p = 3.2e-07", "p = 0.412", "p < 1e-300"
std::string format_number(double value, int significant);
/// Records whose p-value times the record count is below `family_level` (Bonferroni).
std::vector<const RecordResidual*> implausible_records(const CalibrationResult& result, double family_level);

/// On a rejected fit of `problem`: tries the alternative models (each PSD
/// freed wide, the laser mount freed wide, the fixture moved at a step of the
/// residuals), a trend with reach, and writes v.hypotheses and v.diagnosis.
void diagnose(const CalibrationProblem& problem, const SolverOptions& options, const VerdictOptions& vo,
              const CalibrationResult& fit, Verdict& v);

/// For each record set aside, whether it fits under another target's chain
/// or with its PSD readings swapped; appends that to its reason.
void explain_outliers(const CalibrationProblem& problem, const SolverOptions& options, const VerdictOptions& vo,
                      const CalibrationResult& fit, std::map<int, std::string>& reasons);

}  // namespace pointcal::solver::detail
