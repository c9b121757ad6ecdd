// Diagnosis of a rejected fit: alternative models the data might support,
// each one solve, judged by the same chi-square test as the fit itself; and
// for records set aside, the one change that would make them fit.
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <numeric>
#include <optional>
#include <utility>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/solver/chi_square.hpp"
#include "verdict_detail.hpp"

namespace pointcal::solver::detail {
namespace {

// "Wide": a prior loose enough that it does not hold the deviation back,
// tight enough to keep the solve regular: ten times the declared tolerance,
// at least 1 mm and 30 mrad.
kinematics::MountTolerance wide(const std::optional<kinematics::MountTolerance>& declared) {
  kinematics::MountTolerance t{1.0, 0.03};
  if (declared) {
    t.position_mm = std::max(t.position_mm, 10 * declared->position_mm);
    t.angle_rad = std::max(t.angle_rad, 10 * declared->angle_rad);
  }
  return t;
}

/// An alternative's problem starts at the fit's fixture pose; a problem
/// with a fixture prior keeps its guess, which is the prior's centre.
void start_at(CalibrationProblem& p, const CalibrationResult& fit) {
  if (!p.fixture_prior) p.T_base_fixture_guess = fit.T_base_fixture;
}

std::string tolerance_text(const std::optional<kinematics::MountTolerance>& t) {
  if (!t) return "the file declares no tolerance, so the drawing was taken as exact";
  return "beyond its declared tolerance of " + format_number(t->position_mm, 3) + " mm / " +
         format_number(1e3 * t->angle_rad, 3) + " mrad";
}

std::string plausibility(const CalibrationResult& r, double p) {
  return "chi^2/dof " + format_number(r.reduced_chi2, 3) + ", " + format_p(p);
}

/// One alternative model's solve, judged; `extra` its added parameter count.
struct Tried {
  Hypothesis hypothesis;
  double score = 0.0;  // chi2 + 2 extra (Akaike): fewer parameters win a tie
};

Tried judge_alternative(const CalibrationResult& r, const VerdictOptions& vo, int extra, std::string cause,
                        std::string finding) {
  Tried t;
  // Not necessarily converged: a hypothesis may leave directions the data do
  // not see (the second fixture pose's rotation about a PSD seen by point
  // records only), where the solve stops on its iteration limit. A solution
  // whose residuals were evaluated is evidence all the same.
  const bool usable = !r.records.empty() && std::isfinite(r.chi2) && r.dof > 0;
  t.hypothesis.cause = std::move(cause);
  t.hypothesis.p_value = usable ? fit_p_value(r) : 0.0;
  t.hypothesis.reduced_chi2 = r.reduced_chi2;
  t.hypothesis.explains = usable && t.hypothesis.p_value >= vo.fit_p_min;
  t.hypothesis.finding = std::move(finding) + " (" + plausibility(r, t.hypothesis.p_value) + " with it)";
  t.score = usable ? r.chi2 + 2.0 * extra : std::numeric_limits<double>::infinity();
  return t;
}

// A hypothesis is solved like the fit itself (gauges found and held, so that
// the flat delta_1 / fixture-yaw direction does not stall the solve), without
// a robust loss: it is judged by the plain chi-square. One start: every
// caller gives the fit's fixture pose as the estimate, and the alternative is
// a small change of that model, so its minimum is the one next to the fit's
// (the other closed-form starts still run their cheap stage 1, and the
// cheapest distinct minimum of it is the one solved to the end).
SolverOptions quick(const SolverOptions& options) {
  SolverOptions o = options;
  o.analyse = true;
  o.loss = RobustLoss::none;
  o.max_starts = 1;
  return o;
}

Tried try_psd(const CalibrationProblem& problem, const SolverOptions& options, const VerdictOptions& vo,
              const CalibrationResult& fit, std::size_t k) {
  CalibrationProblem p = problem;
  kinematics::Psd& psd = p.fixture.psds[k];
  psd.tolerance = wide(problem.fixture.psds[k].tolerance);
  start_at(p, fit);
  SolverOptions o = quick(options);
  o.free_psd_geometry = true;
  const CalibrationResult r = calibrate(p, o);
  const std::string& id = psd.id;
  const Deviation d = psd_deviation(r, k);
  const std::string finding =
      id + " is not as drawn: the data put its electrical centre (" + format_number(d[0], 3) + ", " +
      format_number(d[1], 3) + ") mm and its normal (" + format_number(1e3 * d[2], 3) + ", " +
      format_number(1e3 * d[3], 3) + ") mrad from the drawing, " +
      tolerance_text(problem.fixture.psds[k].tolerance) + "; re-measure the fixture, or give " + id +
      " a tolerance (fixture.psds[].tolerance) that covers it";
  return judge_alternative(r, vo, 4, id + " not as drawn", finding);
}

Tried try_laser(const CalibrationProblem& problem, const SolverOptions& options, const VerdictOptions& vo,
                const CalibrationResult& fit) {
  CalibrationProblem p = problem;
  p.laser.tolerance = wide(problem.laser.tolerance);
  start_at(p, fit);
  SolverOptions o = quick(options);
  o.free_laser_mount = true;
  const CalibrationResult r = calibrate(p, o);
  const std::string finding =
      "the laser mount is not as the file says: the data put the beam (" + format_number(r.laser_deviation[0], 3) +
      ", " + format_number(r.laser_deviation[1], 3) + ") mm and (" + format_number(1e3 * r.laser_deviation[2], 3) +
      ", " + format_number(1e3 * r.laser_deviation[3], 3) + ") mrad off its nominal line, " +
      tolerance_text(problem.laser.tolerance) + "; re-measure the mount, or give the laser a tolerance that covers it";
  return judge_alternative(r, vo, 4, "laser mount not as given", finding);
}

/// Where the residuals step: for each split k of the record order, the
/// between-segment difference of the mean residual within each group of one
/// target and one PSD (a constant bias per group, as a drawing error gives,
/// does not step); the best few splits, best first.
std::vector<std::size_t> step_candidates(const CalibrationProblem& problem, const CalibrationResult& fit, int count) {
  std::map<int, const RecordResidual*> by_id;
  for (const RecordResidual& r : fit.records) by_id[r.record_id] = &r;
  std::vector<const RecordResidual*> ordered;
  for (const records::Record& rec : problem.records)
    if (by_id.count(rec.id)) ordered.push_back(by_id[rec.id]);
  const std::size_t n = ordered.size(), margin = 3;
  if (n < 2 * margin) return {};
  std::map<std::string, std::vector<std::pair<std::size_t, Eigen::Vector2d>>> groups;
  for (std::size_t i = 0; i < n; ++i)
    for (const PsdResidual& e : ordered[i]->psds) groups[ordered[i]->target + "/" + e.psd].push_back({i, e.residual_mm});
  std::vector<std::pair<double, std::size_t>> scored;
  for (std::size_t k = margin; k + margin <= n; ++k) {
    double stat = 0;
    for (const auto& [key, members] : groups) {
      Eigen::Vector2d sum_b = Eigen::Vector2d::Zero(), sum_a = Eigen::Vector2d::Zero();
      double nb = 0, na = 0;
      for (const auto& [i, e] : members) {
        if (i < k) {
          sum_b += e;
          nb += 1;
        } else {
          sum_a += e;
          na += 1;
        }
      }
      if (nb > 0 && na > 0) stat += nb * na / (nb + na) * (sum_b / nb - sum_a / na).squaredNorm();
    }
    scored.push_back({stat, k});
  }
  std::sort(scored.begin(), scored.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<std::size_t> out;
  for (const auto& candidate : scored) {
    if (static_cast<int>(out.size()) >= count) break;
    const std::size_t k = candidate.second;
    if (std::none_of(out.begin(), out.end(), [&](std::size_t c) { return c + 2 > k && k + 2 > c; })) out.push_back(k);
  }
  // Back to positions in problem.records.
  for (std::size_t& k : out) {
    const int id = ordered[k]->record_id;
    for (std::size_t j = 0; j < problem.records.size(); ++j)
      if (problem.records[j].id == id) k = j;
  }
  return out;
}

Tried try_moved(const CalibrationProblem& problem, const SolverOptions& options, const VerdictOptions& vo,
                const CalibrationResult& fit, std::size_t split) {
  CalibrationProblem p = problem;
  start_at(p, fit);
  SolverOptions o = quick(options);
  for (std::size_t j = split; j < problem.records.size(); ++j) o.second_fixture_records.insert(problem.records[j].id);
  const CalibrationResult r = calibrate(p, o);
  // The size of the move where the data see it: the centres of the PSDs the
  // later records light (the second pose's rotation about a PSD that only
  // point records see is not determined, so the pose difference itself is not).
  std::string size;
  if (r.T_base_fixture_2) {
    double largest = 0;
    std::string which;
    for (std::size_t j = split; j < problem.records.size(); ++j)
      for (const auto& [id, reading] : problem.records[j].psd) {
        const int k = problem.fixture.psd_index(id);
        if (k < 0) continue;
        const Eigen::Vector3d c = problem.fixture.psds[static_cast<std::size_t>(k)].T_fixture_psd.translation();
        const double d = (*r.T_base_fixture_2 * c - r.T_base_fixture * c).norm();
        if (d > largest) {
          largest = d;
          which = id;
        }
      }
    if (!which.empty()) size = " (" + which + "'s centre by about " + format_number(largest, 2) + " mm)";
  }
  const std::string finding = "the residuals step between record " + std::to_string(problem.records[split - 1].id) +
                              " and record " + std::to_string(problem.records[split].id) +
                              ": the fixture (or the robot's base) moved during the session" + size +
                              "; fix it firmly and record the session again, or calibrate from one part only";
  return judge_alternative(r, vo, 6, "fixture moved", finding);
}

double rank_correlation(const std::vector<double>& a, const std::vector<double>& b) {
  auto ranks = [](const std::vector<double>& v) {
    std::vector<std::size_t> order(v.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](std::size_t i, std::size_t j) { return v[i] < v[j]; });
    std::vector<double> r(v.size());
    for (std::size_t k = 0; k < order.size(); ++k) r[order[k]] = static_cast<double>(k);
    return r;
  };
  const std::vector<double> ra = ranks(a), rb = ranks(b);
  const double mean = 0.5 * (static_cast<double>(a.size()) - 1);
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    sab += (ra[k] - mean) * (rb[k] - mean);
    saa += (ra[k] - mean) * (ra[k] - mean);
    sbb += (rb[k] - mean) * (rb[k] - mean);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0.0;
}

/// "The residuals grow with reach" when the records' whitened residuals
/// rank-correlate with the flange's distance from the base.
std::optional<std::string> reach_trend(const CalibrationProblem& problem, const CalibrationResult& fit) {
  std::map<int, const records::Record*> by_id;
  for (const records::Record& r : problem.records) by_id[r.id] = &r;
  std::vector<double> residual, reach;
  for (const RecordResidual& r : fit.records) {
    if (!by_id.count(r.record_id)) continue;
    residual.push_back(r.whitened_norm);
    reach.push_back(kinematics::flange_pose(problem.robot, by_id[r.record_id]->joints).translation().norm());
  }
  if (residual.size() < 10) return std::nullopt;
  const double rho = rank_correlation(residual, reach);
  if (rho < 0.5) return std::nullopt;
  return "the residuals grow with reach (rank correlation " + format_number(rho, 2) +
         " with the flange's distance from the base): the arm's link lengths or joint axes are likely off";
}

void write_diagnosis(std::vector<Tried>& tried, const CalibrationProblem& problem, const CalibrationResult& fit,
                     bool full_model, Verdict& v) {
  std::sort(tried.begin(), tried.end(), [](const Tried& a, const Tried& b) {
    if (a.hypothesis.explains != b.hypothesis.explains) return a.hypothesis.explains;
    return a.score < b.score;
  });
  for (const Tried& t : tried) v.hypotheses.push_back(t.hypothesis);
  const auto trend = reach_trend(problem, fit);
  if (!tried.empty() && tried.front().hypothesis.explains) {
    v.diagnosis.push_back("most likely " + tried.front().hypothesis.finding);
    // Others that explain the data about as well (an Akaike difference below
    // 10: beyond it a model has essentially no support against the best).
    for (std::size_t k = 1; k < tried.size() && tried[k].hypothesis.explains; ++k)
      if (tried[k].score - tried.front().score < 10.0)
        v.diagnosis.push_back("also consistent with the data: " + tried[k].hypothesis.finding);
    return;
  }
  std::string line = "no single PSD, the laser mount, or a fixture moved at one point explains the misfit";
  if (!tried.empty())
    line += " (the best of them, " + tried.front().hypothesis.cause + ", leaves chi^2/dof " +
            format_number(tried.front().hypothesis.reduced_chi2, 3) + ")";
  v.diagnosis.push_back(line);
  if (trend) v.diagnosis.push_back(*trend);
  const std::string geometry =
      full_model ? "most likely the arm's geometry differs from its model beyond what the full model allows (the joint "
                   "origins' errors larger than --link-tolerance-mm/-rad: loosen them; or an error the model has no "
                   "parameter for, such as a gear ratio or a bent tool)"
                 : "most likely the arm's geometry differs from its model beyond the joint offsets (link lengths, joint "
                   "axes: check the robot model, or calibrate the whole kinematic model with --model full)";
  v.diagnosis.push_back(geometry + ", or the noise is larger than the dataset's noise block says (the residuals are " +
                        format_number(std::sqrt(std::max(fit.reduced_chi2, 0.0)), 3) +
                        " times it: re-measure the joint repeatability and PSD noise)");
}

}  // namespace

void diagnose(const CalibrationProblem& problem, const SolverOptions& options, const VerdictOptions& vo,
              const CalibrationResult& fit, Verdict& v) {
  std::vector<Tried> tried;
  std::set<std::string> used;
  for (const records::Record& r : problem.records)
    for (const auto& [id, reading] : r.psd) used.insert(id);
  for (std::size_t k = 0; k < problem.fixture.psds.size(); ++k)
    if (used.count(problem.fixture.psds[k].id)) tried.push_back(try_psd(problem, options, vo, fit, k));
  tried.push_back(try_laser(problem, options, vo, fit));
  for (std::size_t split : step_candidates(problem, fit, 3)) tried.push_back(try_moved(problem, options, vo, fit, split));
  write_diagnosis(tried, problem, fit, options.full_model, v);
}

namespace {

/// The record under an alternative reading of it, solved with the others:
/// its own p-value there, and the whole fit's.
std::optional<std::pair<double, double>> fits_as(const CalibrationProblem& others, const records::Record& changed,
                                                 const SolverOptions& options, const CalibrationResult& fit) {
  CalibrationProblem p = others;
  p.records.push_back(changed);
  start_at(p, fit);
  try {
    const CalibrationResult r = calibrate(p, quick(options));
    if (!r.converged) return std::nullopt;
    for (const RecordResidual& rr : r.records)
      if (rr.record_id == changed.id) return std::make_pair(record_p_value(rr), fit_p_value(r));
  } catch (const std::invalid_argument&) {
    // the alternative names a PSD the chain cannot use: not this one
  }
  return std::nullopt;
}

std::string chain_text(const kinematics::Target& t) {
  std::string s;
  for (const std::string& id : t.chain) s += (s.empty() ? "" : ", ") + id;
  return "[" + s + "]";
}

std::optional<std::string> alternative_reading(const CalibrationProblem& others, const records::Record& record,
                                               const SolverOptions& options, const VerdictOptions& vo,
                                               const CalibrationResult& fit) {
  auto plausible = [&](const std::optional<std::pair<double, double>>& f) {
    return f && f->first >= vo.record_p_min && f->second >= vo.fit_p_min;
  };
  for (const kinematics::Target& t : others.fixture.targets) {
    if (t.id == record.target) continue;
    records::Record relabelled = record;
    relabelled.target = t.id;
    if (plausible(fits_as(others, relabelled, options, fit)))
      return "it fits target " + t.id + "'s chain " + chain_text(t) + ": filed under the wrong target?";
  }
  if (record.psd.size() == 2) {
    records::Record swapped = record;
    auto first = swapped.psd.begin(), second = std::next(first);
    std::swap(first->second, second->second);
    if (plausible(fits_as(others, swapped, options, fit)))
      return "it fits with its " + first->first + " and " + second->first +
             " readings swapped: the two PSD channels were exchanged";
  }
  return std::nullopt;
}

}  // namespace

void explain_outliers(const CalibrationProblem& problem, const SolverOptions& options, const VerdictOptions& vo,
                      const CalibrationResult& fit, std::map<int, std::string>& reasons) {
  constexpr std::size_t kMostExplained = 10;  // each costs a few solves
  std::set<int> aside;
  for (const auto& [id, reason] : reasons) aside.insert(id);
  const CalibrationProblem others = pointcal::solver::without_records(problem, aside);
  std::size_t explained = 0;
  for (auto& [id, reason] : reasons) {
    if (explained++ >= kMostExplained) break;
    const auto record = std::find_if(problem.records.begin(), problem.records.end(),
                                     [id = id](const records::Record& r) { return r.id == id; });
    if (record == problem.records.end()) continue;
    const auto why = alternative_reading(others, *record, options, vo, fit);
    reason += why ? "; " + *why : "; a glitch in one of its joint or PSD readings, or the arm was disturbed";
  }
}

}  // namespace pointcal::solver::detail
