#pragma once
// The unknowns of a PSD calibration, decided once for the solve
// (calibration.cpp) and the observability prediction (observability.cpp):
// which exist, which the options and tolerances free, and each one's prior.
#include <optional>
#include <vector>

#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/link_errors.hpp"
#include "pointcal/solver/parameters.hpp"
#include "prepared_records.hpp"

namespace pointcal::solver::detail {

/// One scalar unknown: what it is, whether it is free before gauges and the
/// full model's selection, and its Gaussian prior's 1-sigma where it has one
/// (its own units; the fixture pose's about the guess, a rotation's per base
/// axis in the rotation vector; every other about 0).
struct LayoutColumn {
  ParameterId id;
  bool free = false;
  std::optional<double> prior_sigma;
};

/// Every unknown in calibrate's order: the offsets, the fixture pose's
/// rotation (3) and translation (3), the second fixture pose's when
/// SolverOptions::second_fixture_records asks for one, 4 per fixture PSD, the
/// laser mount's 4, and with the full model the 5 n origin errors.
struct ParameterLayout {
  int joints = 0, psds = 0, links = 0;
  bool second_fixture = false;
  std::vector<LayoutColumn> columns;

  int offset(int joint) const { return joint; }
  int rotation(bool second = false) const { return joints + (second ? 6 : 0); }
  int translation(bool second = false) const { return rotation(second) + 3; }
  int psd(int k) const { return joints + (second_fixture ? 12 : 6) + 4 * k; }
  int laser() const { return psd(psds); }
  int link() const { return laser() + 4; }
  int size() const { return link() + links; }
  const LayoutColumn& operator[](int column) const { return columns[static_cast<std::size_t>(column)]; }
  /// The four priors of the deviation block starting at `first_column`
  /// (psd(k) or laser()), for a free block.
  Deviation deviation_sigma(int first_column) const;
};

/// Whether a tolerance can be a prior: given, with both sigmas positive.
bool usable_tolerance(const std::optional<kinematics::MountTolerance>& tolerance);

/// The layout of `problem` under `options`; `records` (prepared) say which
/// PSDs any record uses (an unused PSD's deviations are not free).
ParameterLayout parameter_layout(const CalibrationProblem& problem, const SolverOptions& options,
                                 const std::vector<PreparedRecord>& records);

}  // namespace pointcal::solver::detail
