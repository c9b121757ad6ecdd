// The verdict: test the fit, set aside the records that do not belong (found
// at a robust solution, then a plain re-solve without them), and reject what
// the data do not support, with the diagnosis of diagnosis.cpp.
#include "pointcal/solver/verdict.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <set>
#include <string>

#include "pointcal/solver/chi_square.hpp"
#include "pointcal/solver/cross_validation.hpp"
#include "verdict_detail.hpp"

namespace pointcal::solver {

double fit_p_value(const CalibrationResult& result) {
  if (result.dof <= 0) return 1.0;
  return chi_square_upper_tail(std::max(0.0, result.chi2), result.dof);
}

double record_p_value(const RecordResidual& record) {
  const int coordinates = 2 * static_cast<int>(record.psds.size());
  if (coordinates == 0) return 1.0;
  return chi_square_upper_tail(record.whitened_norm * record.whitened_norm, coordinates);
}

std::size_t outlier_limit(const VerdictOptions& options, std::size_t records) {
  return static_cast<std::size_t>(std::floor(options.max_outlier_share * static_cast<double>(records)));
}

CalibrationProblem without_records(const CalibrationProblem& problem, const std::set<int>& record_ids) {
  CalibrationProblem reduced = problem;
  reduced.records.clear();
  for (const records::Record& r : problem.records)
    if (!record_ids.count(r.id)) reduced.records.push_back(r);
  return reduced;
}

CalibrationProblem without_records(const CalibrationProblem& problem, const std::vector<SetAside>& set_aside) {
  std::set<int> ids;
  for (const SetAside& o : set_aside) ids.insert(o.record_id);
  return without_records(problem, ids);
}

namespace detail {

std::string format_p(double p) {
  char text[48];
  if (p < 1e-300) return "p < 1e-300";
  std::snprintf(text, sizeof text, p < 1e-3 ? "p = %.1e" : "p = %.3f", p);
  return text;
}

std::string format_number(double value, int significant) {
  char text[48];
  std::snprintf(text, sizeof text, "%.*g", significant, value);
  return text;
}

std::vector<const RecordResidual*> implausible_records(const CalibrationResult& result, double family_level) {
  std::vector<const RecordResidual*> flagged;
  const double n = static_cast<double>(std::max<std::size_t>(1, result.records.size()));
  for (const RecordResidual& r : result.records)
    if (record_p_value(r) * n < family_level) flagged.push_back(&r);
  return flagged;
}

}  // namespace detail

namespace {

using detail::format_number;
using detail::format_p;

SolverOptions robust_options(const SolverOptions& options) {
  SolverOptions robust = options;
  if (robust.loss == RobustLoss::none) {
    robust.loss = RobustLoss::cauchy;
    robust.loss_scale = 3.0;
  }
  return robust;
}

std::string outlier_reason(const RecordResidual& r) {
  const int coordinates = 2 * static_cast<int>(r.psds.size());
  return "does not fit the other records: its residual is " + format_number(r.whitened_norm, 3) +
         " sigma of its noise (" + format_p(record_p_value(r)) + " over " + std::to_string(coordinates) +
         " coordinates, at the robust fit)";
}

/// The outlier search: at most `rounds` times, find the implausible records
/// at a robust solution of what is left, set them aside and re-solve plainly.
/// Ends with `out.result` the plain solve without the records set aside.
void set_aside_outliers(const CalibrationProblem& problem, const SolverOptions& options,
                        const VerdictOptions& vo, std::size_t limit, CheckedCalibration& out,
                        std::map<int, std::string>& reasons) {
  const SolverOptions robust = robust_options(options);
  std::set<int> aside;
  for (const auto& [id, reason] : reasons) aside.insert(id);
  CalibrationProblem current = without_records(problem, aside);
  for (int round = 0; round < vo.max_outlier_rounds; ++round) {
    const CalibrationResult at_robust = calibrate(current, robust);
    if (!at_robust.converged) break;
    const auto flagged = detail::implausible_records(at_robust, vo.record_p_min);
    if (flagged.empty()) break;
    for (const RecordResidual* r : flagged) {
      aside.insert(r->record_id);
      reasons[r->record_id] = outlier_reason(*r);
    }
    if (aside.size() > limit) return;  // too many: systematic, rejected by the caller
    current = without_records(problem, aside);
    CalibrationResult plain = calibrate(current, options);
    if (!plain.converged) return;
    const bool plausible =
        fit_p_value(plain) >= vo.fit_p_min && detail::implausible_records(plain, vo.record_p_min).empty();
    out.result = std::move(plain);
    if (plausible) return;
  }
}

bool lights_its_chain(const CalibrationProblem& problem, const records::Record& r) {
  const int t = problem.fixture.target_index(r.target);
  if (t < 0) return false;
  for (const std::string& id : problem.fixture.targets[static_cast<std::size_t>(t)].chain)
    if (r.psd.count(id)) return true;
  return false;
}

/// One record whose beam cannot reach its target's chain (a record filed
/// under the wrong target: the light cannot meet the PSDs in that order)
/// fails every start. Those records, found at the start that leaves the
/// fewest of them, are set aside and the solve repeated.
void set_aside_unreachable(const CalibrationProblem& problem, const SolverOptions& options, std::size_t limit,
                           CheckedCalibration& out, std::map<int, std::string>& reasons) {
  std::vector<Eigen::Isometry3d> starts;
  if (problem.T_base_fixture_guess) starts.push_back(*problem.T_base_fixture_guess);
  else starts = fixture_pose_candidates(problem);
  std::set<int> best;
  bool found = false;
  for (const Eigen::Isometry3d& start : starts) {
    CalibrationResult at_start;
    at_start.offsets_rad = Eigen::VectorXd::Zero(problem.robot.joint_count());
    at_start.T_base_fixture = start;
    const auto residuals = evaluate_records(problem, at_start);
    std::set<int> unreachable;
    for (std::size_t k = 0; k < residuals.size(); ++k)
      if (!residuals[k] && lights_its_chain(problem, problem.records[k])) unreachable.insert(problem.records[k].id);
    if (!found || unreachable.size() < best.size()) best = unreachable;
    found = true;
  }
  if (best.empty() || best.size() > limit) return;
  CalibrationResult reduced = calibrate(without_records(problem, best), options);
  if (!reduced.converged) return;
  out.result = std::move(reduced);
  for (int id : best) {
    const auto& r = *std::find_if(problem.records.begin(), problem.records.end(),
                                  [id](const records::Record& rec) { return rec.id == id; });
    reasons[id] = "its beam cannot reach target " + r.target + "'s chain at the fixture's pose (the light cannot "
                  "meet those PSDs in that order)";
  }
}

void reject(Verdict& v, std::string why) {
  v.accepted = false;
  v.rejection = std::move(why);
}

std::string misfit_sentence(const CalibrationResult& r, double p) {
  return "the fit does not agree with the noise model: chi^2 = " + format_number(r.chi2, 4) + " for " +
         std::to_string(r.dof) + " degrees of freedom (chi^2/dof " + format_number(r.reduced_chi2, 3) + ", " +
         format_p(p) + "); the residuals are " + format_number(std::sqrt(std::max(r.reduced_chi2, 0.0)), 3) +
         " times what the noise block allows";
}

/// What a deviation with a prior belongs to, in words: a PSD (its id), the
/// laser mount, or a joint's origin.
std::string deviation_owner(const NamedParameter& p, const kinematics::Fixture& fixture) {
  switch (p.id.kind) {
    case ParameterKind::laser_deviation: return "the laser mount";
    case ParameterKind::origin_error: return "joint " + std::to_string(p.id.index + 1) + "'s origin";
    case ParameterKind::psd_deviation: return fixture.psds.at(static_cast<std::size_t>(p.id.index)).id;
    default: return p.name;  // not a deviation (implausible_priors skips the others)
  }
}

/// The deviations estimated with a tolerance as their prior (PSDs, the laser
/// mount), tested together: their squared sizes in units of their
/// tolerances against chi-square of their count (an upper bound: a
/// deviation the data determine weakly is shrunk toward 0). Too large: the
/// file's tolerances do not hold; the message names the largest.
std::optional<std::string> implausible_priors(const CalibrationResult& r, const kinematics::Fixture& fixture,
                                              double level) {
  std::map<std::string, std::pair<double, int>> groups;  // "PSD1", "the laser mount" -> (sum of squares, count)
  double total = 0;
  int count = 0;
  for (const NamedParameter& p : r.parameters) {
    if (!p.prior_sigma || !(*p.prior_sigma > 0)) continue;
    // The files' tolerances only: an offset's prior (CalibrationProblem::offset_prior_rad) is no drawing's.
    if (p.id.kind != ParameterKind::psd_deviation && p.id.kind != ParameterKind::laser_deviation &&
        p.id.kind != ParameterKind::origin_error)
      continue;
    const double z2 = (p.value / *p.prior_sigma) * (p.value / *p.prior_sigma);
    auto& g = groups[deviation_owner(p, fixture)];
    g.first += z2;
    g.second += 1;
    total += z2;
    count += 1;
  }
  if (count == 0) return std::nullopt;
  const double p = chi_square_upper_tail(total, count);
  if (p >= level) return std::nullopt;
  std::vector<std::pair<double, std::string>> ranked;
  for (const auto& [what, g] : groups)
    ranked.push_back({g.first / g.second, what + " (" + format_number(std::sqrt(g.first / g.second), 3) + " times)"});
  std::sort(ranked.rbegin(), ranked.rend());
  std::string list;
  bool origins = false;
  for (std::size_t k = 0; k < ranked.size() && k < 2; ++k) {
    list += (k ? ", " : "") + ranked[k].second;
    origins = origins || ranked[k].second.find("'s origin") != std::string::npos;
  }
  return "the deviations estimated within their tolerances come out beyond them (" + format_p(p) + " over " +
         std::to_string(count) + " coordinates; largest " + list + " the tolerance): the cell is not within the " +
         (origins ? "tolerances declared (for the joint origins --link-tolerance-mm and --link-tolerance-rad: the arm is "
                    "further off than they allow)"
                  : "tolerances the files declare");
}

void judge(const CalibrationProblem& problem, const SolverOptions& options, const VerdictOptions& vo,
           std::size_t limit, CheckedCalibration& out, const std::map<int, std::string>& reasons) {
  Verdict& v = out.verdict;
  const CalibrationResult& r = out.result;
  v.p_value = fit_p_value(r);
  // Too many to set aside: the result keeps every record, none is listed as set aside.
  if (reasons.size() <= limit)
    for (const auto& [id, reason] : reasons) v.outliers.push_back({id, reason});
  const auto still = detail::implausible_records(r, vo.record_p_min);
  const auto prior = implausible_priors(r, problem.fixture, vo.fit_p_min);
  if (reasons.size() > limit) {
    reject(v, std::to_string(reasons.size()) + " of " + std::to_string(problem.records.size()) +
                  " records do not fit the others (more than the " + format_number(100 * vo.max_outlier_share, 3) +
                  " % that may be set aside): the misfit is systematic, not a few bad records");
  } else if (v.p_value < vo.fit_p_min) {
    reject(v, misfit_sentence(r, v.p_value));
  } else if (prior) {
    reject(v, *prior);
  } else if (!still.empty()) {
    reject(v, std::to_string(still.size()) + " record(s) still do not fit after setting aside the others (record " +
                  std::to_string(still.front()->record_id) + ": " + outlier_reason(*still.front()) + ")");
  } else {
    v.accepted = true;
  }
  v.notes.push_back("fit: chi^2 = " + format_number(r.chi2, 4) + " for " + std::to_string(r.dof) +
                    " degrees of freedom, " + format_p(v.p_value) + " (rejected below " +
                    format_number(vo.fit_p_min, 2) + ")");
  v.notes.push_back("records: each tested against chi-square of its coordinates, family-wise level " +
                    format_number(vo.record_p_min, 2) + "; " + std::to_string(v.outliers.size()) + " set aside");
  if (!v.accepted && vo.diagnose) {
    detail::diagnose(without_records(problem, v.outliers), options, vo, r, v);
  }
}

}  // namespace

CheckedCalibration calibrate_with_verdict(const CalibrationProblem& problem, const SolverOptions& options,
                                          const VerdictOptions& verdict_options) {
  CheckedCalibration out;
  std::map<int, std::string> reasons;
  // The share of the records that may be set aside, computed once for every step.
  const std::size_t limit = outlier_limit(verdict_options, problem.records.size());
  out.result = calibrate(problem, options);
  if (!out.result.converged) set_aside_unreachable(problem, options, limit, out, reasons);
  if (!out.result.converged) {
    reject(out.verdict, "the solve did not converge: " + out.result.status);
    return out;
  }
  const bool plausible = reasons.empty() && fit_p_value(out.result) >= verdict_options.fit_p_min &&
                         detail::implausible_records(out.result, verdict_options.record_p_min).empty();
  if (!plausible) set_aside_outliers(problem, options, verdict_options, limit, out, reasons);
  if (!reasons.empty() && reasons.size() <= limit)
    detail::explain_outliers(problem, options, verdict_options, out.result, reasons);
  judge(problem, options, verdict_options, limit, out, reasons);
  return out;
}

HeldOutTest held_out_test(const CrossValidation& validation) {
  HeldOutTest t;
  t.chi2 = std::max(0.0, validation.held_out_chi2);
  t.dof = validation.held_out_coordinates;
  if (t.dof > 0) {
    t.p_value = chi_square_upper_tail(t.chi2, t.dof);
    t.ratio = std::sqrt(t.chi2 / t.dof);
  }
  if (!validation.fold_inflation.empty()) {
    double sum = 0;
    for (double f : validation.fold_inflation) sum += f;
    t.mean_inflation = sum / static_cast<double>(validation.fold_inflation.size());
  }
  return t;
}

void judge_held_out(const CrossValidation& validation, const VerdictOptions& options, Verdict& verdict) {
  using detail::format_number;
  using detail::format_p;
  const HeldOutTest t = held_out_test(validation);
  if (t.dof == 0) {
    verdict.notes.push_back("held out: no record of the " + std::to_string(validation.folds) +
                            " folds could be predicted, so the held-out test was not made");
    return;
  }
  verdict.held_out_p_value = t.p_value;
  verdict.notes.push_back("held out (" + std::to_string(validation.folds) + " folds): chi^2 = " +
                          format_number(t.chi2, 4) + " for " + std::to_string(t.dof) + " coordinates, " +
                          format_p(t.p_value) + " (rejected below " + format_number(options.fit_p_min, 2) +
                          "; residuals whitened by the noise model and the fold fits' parameter uncertainty: predicted variance " +
                          format_number(t.mean_inflation, 3) + " times the noise's)");
  if (!verdict.accepted || t.p_value >= options.fit_p_min) return;
  verdict.accepted = false;
  verdict.rejection =
      "records held out of the fit are predicted " + format_number(t.ratio, 3) +
      " times worse than the noise model allows (chi^2 = " + format_number(t.chi2, 4) + " for " +
      std::to_string(t.dof) + " held-out coordinates in " + std::to_string(validation.folds) + " folds, " +
      format_p(t.p_value) + "), though the fit agrees with the records it saw: the model overfits (too few or "
      "too similar poses for the parameters freed) or the session drifts (the fixture or the arm moving slowly)";
  verdict.diagnosis.push_back(
      "the calibration does not predict records it did not see: record more poses, spread over the workspace and "
      "over the session (each target and PSD seen from several arm configurations), check that the fixture and "
      "the robot's base are fixed firmly, and calibrate again; if the PSD and laser tolerances of the files are "
      "known to be tighter, declare them");
}

}  // namespace pointcal::solver
