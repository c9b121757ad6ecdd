#pragma once
/// The verdict on a contact (ball-in-socket) fit, as docs/VERDICT.md judges
/// the PSD fits (issue 19): postures that do not belong set aside and named,
/// and a fit the noise model cannot explain rejected, in words.
///
/// - each posture: its whitened residual |W (s_k - ball)|^2 against
///   chi-square(3); below record_p_min / postures (Bonferroni over the
///   dataset) it is an outlier (a ball not seated, a slip, a reading taken
///   while moving). The grossest flagged postures (chi2 at least half the
///   worst's) are set aside and the fit repeated until none is flagged (a
///   few gross postures drag the fit and flag good ones, which the refit
///   clears); more than max_outlier_share of the
///   postures set aside, or a socket left with fewer than 3, rejects (the
///   misfit is systematic, not a few bad postures). Postures of one socket
///   set aside in runs of 4 or more consecutive records get a warning: the
///   block or the ball moved during the run.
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

/// `--model full` against `--model offsets` on what neither fit saw. With
/// three placements or more (ContactProblem::socket_groups): each placement
/// left out in turn, scored by the recordings' metric (mean distance of its
/// balls from their own per-socket mean, under the model fitted on the
/// others). Otherwise k-fold over the postures (every k-th posture of each
/// socket left out), scored by the mean distance of the left-out balls from
/// their socket as the fold's fit placed it.
struct ContactHeldOut {
  std::string scheme;       ///< "placements" or "postures"
  int folds = 0;            ///< folds that left something out (fits per model)
  int held_out = 0;         ///< held-out distances the means are over (0: no comparison was possible)
  double full_mm = 0.0;     ///< mean held-out distance, full model
  double offsets_mm = 0.0;  ///< the same, offsets model
  /// The full model predicts worse than the offsets (strictly; no margin:
  /// when the two tie within noise either outcome costs nothing, the
  /// rejection's advice being the offsets model).
  bool full_is_worse() const { return held_out > 0 && full_mm > offsets_mm; }
};

/// A socket with a single posture stays in every fold's training and is not
/// scored; the means are over every held-out distance (not per fold).
/// Throws std::invalid_argument for folds < 2.
ContactHeldOut compare_held_out(const ContactProblem& problem, const ContactOptions& full_options, int folds = 5);

}  // namespace pointcal::solver
