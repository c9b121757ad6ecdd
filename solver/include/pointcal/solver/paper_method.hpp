#pragma once
/// The seed paper's formulation, kept as a baseline (issue 6, `--method
/// paper`): for each record the beam line from forward kinematics at q +
/// delta (nominal laser); for pairs of records of different targets, the
/// midpoint of the common perpendicular of their lines; residual = those
/// midpoints minus their mean (mm, unweighted); bounded least squares with
/// |delta_i| <= bound. Generalised to fixtures with several meeting points:
/// only records whose chains start at the same PSD (lines through the same
/// point) are paired, and each such group has its own mean.
/// No fixture pose, no PSD readings, no noise model.
/// It reports its own conditioning (singular values of its Jacobian).

#include "pointcal/solver/calibration.hpp"

namespace pointcal::solver {

struct PaperOptions {
  double bound_rad = 0.0785;              ///< lsqnonlin's bounds in the original
  double parallel_tolerance_rad = 0.01;   ///< line pairs closer to parallel are skipped (no common perpendicular)
  int max_pairs = 4096;                   ///< beyond this an even subset of the pairs is used
  double ill_conditioned_above = 1e4;     ///< condition number that earns a warning
  double null_tolerance = 1e-8;           ///< relative singular value counted as null
  int max_iterations = 200;
};

/// Result fields as the full model's; `method` = "paper". Sigma are absent
/// (the method has no noise model); `identifiable` comes from the SVD of its
/// Jacobian; T_base_fixture is not estimated: the given guess (else the
/// closed-form start) is reported with a warning. `residual_rms_mm` is the
/// RMS of the midpoint residuals. Throws like calibrate() on bad records.
CalibrationResult calibrate_paper(const CalibrationProblem& problem, const PaperOptions& options = {});

}  // namespace pointcal::solver
