#pragma once
/// The chi-square distribution's upper tail, for testing a fit against its
/// noise model: a whitened residual of k coordinates under a true model is
/// chi-square with k degrees of freedom.

namespace pointcal::solver {

/// P(X >= chi2) for X ~ chi-square(dof): the regularised upper incomplete
/// gamma function Q(dof / 2, chi2 / 2). Throws std::invalid_argument for
/// dof <= 0 or a negative or non-finite chi2. Accurate to about 1e-12
/// relative; values below the smallest double are 0.
double chi_square_upper_tail(double chi2, double dof);

}  // namespace pointcal::solver
