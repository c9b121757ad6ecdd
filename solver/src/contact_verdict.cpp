#include "pointcal/solver/contact_verdict.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/solver/chi_square.hpp"

namespace pointcal::solver {
namespace {

// The sentence for a posture set aside.
std::string outlier_reason(const ContactProblem& problem, const ContactResult& result, std::size_t r, double p) {
  char text[360];
  std::snprintf(text, sizeof text,
                "in socket %s the ball sits %.3g mm from where the other postures put the socket, %.3g times what "
                "the joint and contact noise allow (p = %.1e): probably not seated (or the arm moved while read); "
                "set aside",
                problem.socket_names[static_cast<std::size_t>(problem.records[r].socket)].c_str(),
                result.record_residuals_mm[r].norm(), std::sqrt(result.record_chi2[r] / 3.0), p);
  return text;
}

std::string misfit_rejection(const ContactResult& r, double p) {
  char text[640];
  std::snprintf(text, sizeof text,
                "the fit does not agree with the noise model: chi^2/dof %.3g for %d degrees of freedom (p = %.1e); "
                "the postures of a socket scatter %.3g times what the joint and contact noise allow: %s",
                r.reduced_chi2, r.dof, p, std::sqrt(std::max(r.reduced_chi2, 0.0)),
                r.link_parameters.empty()
                    ? "the arm's geometry differs from its model beyond the joint offsets and the ball centre (link "
                      "lengths, joint axes: try --model full), or the noise is larger than stated"
                    : "even the full model (offsets, every joint origin's error, the ball centre) does not explain "
                      "them: postures where the ball was not seated, a socket that moved, joint backlash or elasticity, "
                      "or a noise larger than stated");
  return text;
}

// The problem restricted to the records `keep` says, with the sockets that
// keep no record dropped (indices and distances remapped).
ContactProblem subset(const ContactProblem& problem, const std::vector<bool>& keep) {
  std::vector<int> count(problem.socket_names.size(), 0);
  for (std::size_t r = 0; r < problem.records.size(); ++r)
    if (keep[r]) ++count[static_cast<std::size_t>(problem.records[r].socket)];
  ContactProblem out = problem;
  out.socket_names.clear();
  out.socket_groups.clear();
  out.records.clear();
  out.distances.clear();
  std::vector<int> index(problem.socket_names.size(), -1);
  for (std::size_t k = 0; k < problem.socket_names.size(); ++k) {
    if (count[k] == 0) continue;
    index[k] = static_cast<int>(out.socket_names.size());
    out.socket_names.push_back(problem.socket_names[k]);
    if (!problem.socket_groups.empty()) out.socket_groups.push_back(problem.socket_groups[k]);
  }
  for (std::size_t r = 0; r < problem.records.size(); ++r)
    if (keep[r]) {
      out.records.push_back(problem.records[r]);
      out.records.back().socket = index[static_cast<std::size_t>(problem.records[r].socket)];
    }
  for (const ContactDistance& d : problem.distances)
    if (index[static_cast<std::size_t>(d.socket_a)] >= 0 && index[static_cast<std::size_t>(d.socket_b)] >= 0)
      out.distances.push_back({index[static_cast<std::size_t>(d.socket_a)], index[static_cast<std::size_t>(d.socket_b)], d.distance_mm});
  return out;
}

Eigen::Vector3d ball_of(const ContactResult& fit, const kinematics::RobotModel& model, const ContactRecord& record) {
  return kinematics::flange_pose(model, record.joints_q_rad, fit.offsets_rad) * fit.tool_point_tip_mm;
}

// Leave one placement out: the distances of its balls from their own
// per-socket mean (sum, count); a socket with a single posture says nothing.
std::pair<double, int> held_out_placement(const ContactProblem& problem, const std::vector<bool>& train, const ContactOptions& options) {
  const ContactProblem fit_problem = subset(problem, train);
  const ContactResult fit = calibrate_contacts(fit_problem, options);
  const kinematics::RobotModel model = calibrated_model(problem.robot, fit);
  std::map<int, std::vector<Eigen::Vector3d>> balls;
  for (std::size_t r = 0; r < problem.records.size(); ++r)
    if (!train[r]) balls[problem.records[r].socket].push_back(ball_of(fit, model, problem.records[r]));
  double sum = 0.0;
  int count = 0;
  for (const auto& [socket, list] : balls) {
    if (list.size() < 2) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& b : list) mean += b / static_cast<double>(list.size());
    for (const Eigen::Vector3d& b : list) sum += (b - mean).norm(), ++count;
  }
  return {sum, count};
}

// k-fold over postures: the distances of the left-out balls from their socket as the fold's fit placed it (sum, count).
std::pair<double, int> held_out_postures(const ContactProblem& problem, const std::vector<bool>& train, const ContactOptions& options) {
  const ContactProblem fit_problem = subset(problem, train);
  const ContactResult fit = calibrate_contacts(fit_problem, options);
  const kinematics::RobotModel model = calibrated_model(problem.robot, fit);
  double sum = 0.0;
  int count = 0;
  for (std::size_t r = 0; r < problem.records.size(); ++r) {
    if (train[r]) continue;
    const std::string& name = problem.socket_names[static_cast<std::size_t>(problem.records[r].socket)];
    const auto it = std::find(fit_problem.socket_names.begin(), fit_problem.socket_names.end(), name);
    const Eigen::Vector3d& socket = fit.sockets[static_cast<std::size_t>(it - fit_problem.socket_names.begin())].position_base_mm;
    sum += (ball_of(fit, model, problem.records[r]) - socket).norm();
    ++count;
  }
  return {sum, count};
}

// Postures set aside in runs of consecutive records of one socket: the block
// or the ball moved during the run (a clamp let go, the block was knocked),
// which single bad seats do not explain. One warning per socket.
std::vector<std::string> run_warnings(const ContactProblem& recorded, const std::vector<SetAside>& outliers) {
  const ContactProblem& problem = recorded;  // every posture, the set-aside ones included
  std::map<int, int> socket_of;  // record id -> socket
  std::map<int, int> per_socket;
  for (const ContactRecord& r : problem.records) {
    socket_of[r.record_id] = r.socket;
    ++per_socket[r.socket];
  }
  std::map<int, std::vector<int>> set_aside;  // socket -> ids, ascending
  for (const SetAside& o : outliers) set_aside[socket_of[o.record_id]].push_back(o.record_id);
  std::vector<std::string> warnings;
  for (const auto& [socket, ids] : set_aside) {
    std::string runs;
    int in_runs = 0;
    for (std::size_t a = 0; a < ids.size();) {
      std::size_t b = a;
      while (b + 1 < ids.size() && ids[b + 1] == ids[b] + 1) ++b;
      if (b - a + 1 >= 4) {
        runs += (runs.empty() ? "" : ", ") + std::to_string(ids[a]) + "-" + std::to_string(ids[b]);
        in_runs += static_cast<int>(b - a + 1);
      }
      a = b + 1;
    }
    if (runs.empty()) continue;
    warnings.push_back("socket " + problem.socket_names[static_cast<std::size_t>(socket)] + ": " + std::to_string(in_runs) +
                       " of its " + std::to_string(per_socket[socket]) +
                       " postures set aside in runs of consecutive records (" + runs +
                       "): the block or the ball moved during those runs, which single bad seats do not explain; check "
                       "its clamping and record that socket again");
  }
  return warnings;
}

}  // namespace

ContactHeldOut compare_held_out(const ContactProblem& problem, const ContactOptions& full_options, int folds) {
  if (folds < 2) throw std::invalid_argument("held-out comparison: expected 2 folds or more, got " + std::to_string(folds));
  ContactOptions offsets_options = full_options;
  offsets_options.full_model = false;
  ContactHeldOut out;
  std::vector<std::string> groups;
  for (const std::string& g : problem.socket_groups)
    if (std::find(groups.begin(), groups.end(), g) == groups.end()) groups.push_back(g);
  std::vector<std::vector<bool>> trains;
  if (groups.size() >= 3 && problem.socket_groups.size() == problem.socket_names.size()) {
    out.scheme = "placements";
    for (const std::string& g : groups) {
      std::vector<bool> train;
      for (const ContactRecord& r : problem.records) train.push_back(problem.socket_groups[static_cast<std::size_t>(r.socket)] != g);
      trains.push_back(train);
    }
  } else {
    out.scheme = "postures";
    // A socket with fewer than 2 postures stays in every fold's training
    // (leaving its only posture out would leave nothing to place the socket by).
    std::vector<int> total(problem.socket_names.size(), 0), seen(problem.socket_names.size(), 0);
    for (const ContactRecord& r : problem.records) ++total[static_cast<std::size_t>(r.socket)];
    std::vector<int> fold_of;
    for (const ContactRecord& r : problem.records) {
      const auto k = static_cast<std::size_t>(r.socket);
      fold_of.push_back(total[k] < 2 ? -1 : seen[k]++ % folds);
    }
    for (int f = 0; f < folds; ++f) {
      std::vector<bool> train;
      for (int v : fold_of) train.push_back(v != f);
      trains.push_back(train);
    }
  }
  // Every held-out distance counts once: the means are over postures, not folds.
  double full_sum = 0.0, offsets_sum = 0.0;
  int full_count = 0, offsets_count = 0;
  for (const std::vector<bool>& train : trains) {
    if (std::find(train.begin(), train.end(), false) == train.end()) continue;  // leaves nothing out
    const bool by_placement = out.scheme == "placements";
    const auto full = by_placement ? held_out_placement(problem, train, full_options) : held_out_postures(problem, train, full_options);
    const auto offsets =
        by_placement ? held_out_placement(problem, train, offsets_options) : held_out_postures(problem, train, offsets_options);
    if (full.second == 0) continue;
    full_sum += full.first, full_count += full.second;
    offsets_sum += offsets.first, offsets_count += offsets.second;
    ++out.folds;
  }
  out.held_out = full_count;
  if (full_count > 0) out.full_mm = full_sum / full_count;
  if (offsets_count > 0) out.offsets_mm = offsets_sum / offsets_count;
  return out;
}

CheckedContacts calibrate_contacts_with_verdict(const ContactProblem& problem, const ContactOptions& options,
                                                const VerdictOptions& verdict_options) {
  CheckedContacts out;
  out.problem = problem;
  out.result = calibrate_contacts(out.problem, options);
  const std::size_t postures = problem.records.size();
  const std::size_t limit = outlier_limit(verdict_options, postures);
  const double level = verdict_options.record_p_min / static_cast<double>(postures);
  // Each round sets aside the grossest of the flagged postures (chi2 at least
  // half the worst's) and fits again: a few gross postures drag the fit and
  // flag good ones beside them, which the refit clears.
  while (out.result.converged && out.rejection.empty()) {
    std::vector<std::pair<std::size_t, double>> flagged;
    double worst = 0.0;
    for (std::size_t r = 0; r < out.problem.records.size(); ++r) {
      const double p = chi_square_upper_tail(out.result.record_chi2[r], 3.0);
      if (p < level) {
        flagged.push_back({r, p});
        worst = std::max(worst, out.result.record_chi2[r]);
      }
    }
    if (flagged.empty()) break;
    std::vector<bool> drop(out.problem.records.size(), false);
    std::size_t gross = 0;
    for (const auto& [r, p] : flagged)
      if (out.result.record_chi2[r] >= 0.5 * worst) drop[r] = true, ++gross;
    if (out.outliers.size() + gross > limit) {
      out.rejection = std::to_string(out.outliers.size() + flagged.size()) + " of " + std::to_string(postures) +
                      " postures disagree with the others beyond the noise (more than " +
                      std::to_string(static_cast<int>(100 * verdict_options.max_outlier_share)) +
                      " % may be set aside): the misfit is systematic, not a few bad postures";
      break;
    }
    std::vector<ContactRecord> kept;
    std::map<int, int> per_socket, dropped;
    for (const auto& [r, p] : flagged)
      if (drop[r]) out.outliers.push_back({out.problem.records[r].record_id, outlier_reason(out.problem, out.result, r, p)});
    for (std::size_t r = 0; r < out.problem.records.size(); ++r)
      ++(drop[r] ? dropped : per_socket)[out.problem.records[r].socket];
    for (std::size_t r = 0; r < out.problem.records.size(); ++r)
      if (!drop[r]) kept.push_back(out.problem.records[r]);
    for (std::size_t k = 0; k < out.problem.socket_names.size() && out.rejection.empty(); ++k)
      if (dropped[static_cast<int>(k)] > 0 && per_socket[static_cast<int>(k)] < 3)
        out.rejection = "socket " + out.problem.socket_names[k] + " would keep fewer than 3 postures once its "
                        "disagreeing ones are set aside: record it again";
    if (!out.rejection.empty()) break;
    out.problem.records = kept;
    out.result = calibrate_contacts(out.problem, options);
  }
  std::sort(out.outliers.begin(), out.outliers.end(),
            [](const SetAside& a, const SetAside& b) { return a.record_id < b.record_id; });
  for (std::string& w : run_warnings(problem, out.outliers)) out.result.warnings.push_back(std::move(w));
  out.p_value = out.result.dof > 0 ? chi_square_upper_tail(std::max(0.0, out.result.chi2), out.result.dof) : 1.0;
  if (out.rejection.empty() && !out.result.converged) out.rejection = "the solve did not converge: " + out.result.status;
  if (out.rejection.empty() && out.p_value < verdict_options.fit_p_min) out.rejection = misfit_rejection(out.result, out.p_value);
  out.accepted = out.rejection.empty();
  return out;
}

}  // namespace pointcal::solver
