#pragma once
/// The verdict on a contact (ball-in-socket) fit, as docs/VERDICT.md judges
/// the PSD fits (issue 19): postures that do not belong set aside and named,
/// and a fit the noise model cannot explain rejected, in words.
///
/// - each posture: its whitened residual |W (s_k - ball)|^2 against
///   chi-square(3); below record_p_min / postures (Bonferroni over the
///   dataset) it is an outlier (a ball not seated, a slip, a reading taken
///   while moving). The flagged postures are set aside and the fit repeated,
///   up to max_outlier_rounds times; more than max_outlier_share of the
///   postures set aside, or a socket left with fewer than 3, rejects (the
///   misfit is systematic, not a few bad postures).
/// - the whole fit: not converged, or chi2 (data and priors) with a p-value
///   below fit_p_min against chi-square(dof), rejects.

#include <string>
#include <vector>

#include "pointcal/solver/contact_calibration.hpp"
#include "pointcal/solver/verdict.hpp"

namespace pointcal::solver {

struct CheckedContacts {
  ContactProblem problem;  ///< the problem solved last (without the outliers)
  ContactResult result;
  bool accepted = false;
  std::string rejection;           ///< empty when accepted
  double p_value = 0.0;            ///< the final fit's chi-square p-value
  std::vector<SetAside> outliers;  ///< in record order
};

/// Solves, sets aside the postures that do not belong, judges the fit.
/// Throws what calibrate_contacts throws for misuse.
CheckedContacts calibrate_contacts_with_verdict(const ContactProblem& problem, const ContactOptions& options = {},
                                                const VerdictOptions& verdict_options = {});

}  // namespace pointcal::solver
