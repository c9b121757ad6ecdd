#include "pointcal/solver/contact_verdict.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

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

}  // namespace

CheckedContacts calibrate_contacts_with_verdict(const ContactProblem& problem, const ContactOptions& options,
                                                const VerdictOptions& verdict_options) {
  CheckedContacts out;
  out.problem = problem;
  out.result = calibrate_contacts(out.problem, options);
  const std::size_t postures = problem.records.size();
  const std::size_t limit = outlier_limit(verdict_options, postures);
  const double level = verdict_options.record_p_min / static_cast<double>(postures);
  for (int round = 0; round < verdict_options.max_outlier_rounds && out.result.converged; ++round) {
    std::vector<std::pair<std::size_t, double>> flagged;
    for (std::size_t r = 0; r < out.problem.records.size(); ++r) {
      const double p = chi_square_upper_tail(out.result.record_chi2[r], 3.0);
      if (p < level) flagged.push_back({r, p});
    }
    if (flagged.empty()) break;
    if (out.outliers.size() + flagged.size() > limit) {
      out.rejection = std::to_string(out.outliers.size() + flagged.size()) + " of " + std::to_string(postures) +
                      " postures disagree with the others beyond the noise (more than " +
                      std::to_string(static_cast<int>(100 * verdict_options.max_outlier_share)) +
                      " % may be set aside): the misfit is systematic, not a few bad postures";
      break;
    }
    std::vector<ContactRecord> kept;
    std::vector<bool> drop(out.problem.records.size(), false);
    for (const auto& [r, p] : flagged) {
      drop[r] = true;
      out.outliers.push_back({out.problem.records[r].record_id, outlier_reason(out.problem, out.result, r, p)});
    }
    for (std::size_t r = 0; r < out.problem.records.size(); ++r)
      if (!drop[r]) kept.push_back(out.problem.records[r]);
    std::map<int, int> per_socket;
    for (const ContactRecord& record : kept) ++per_socket[record.socket];
    for (std::size_t k = 0; k < out.problem.socket_names.size(); ++k)
      if (per_socket[static_cast<int>(k)] < 3 && out.rejection.empty())
        out.rejection = "socket " + out.problem.socket_names[k] + " would keep fewer than 3 postures once its "
                        "disagreeing ones are set aside: record it again";
    if (!out.rejection.empty()) break;
    out.problem.records = kept;
    out.result = calibrate_contacts(out.problem, options);
  }
  std::sort(out.outliers.begin(), out.outliers.end(),
            [](const SetAside& a, const SetAside& b) { return a.record_id < b.record_id; });
  out.p_value = out.result.dof > 0 ? chi_square_upper_tail(std::max(0.0, out.result.chi2), out.result.dof) : 1.0;
  if (out.rejection.empty() && !out.result.converged) out.rejection = "the solve did not converge: " + out.result.status;
  if (out.rejection.empty() && out.p_value < verdict_options.fit_p_min) out.rejection = misfit_rejection(out.result, out.p_value);
  out.accepted = out.rejection.empty();
  return out;
}

}  // namespace pointcal::solver
