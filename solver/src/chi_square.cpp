// Q(a, x) by its power series where x < a + 1 (then Q = 1 - P) and by the
// continued fraction (modified Lentz) elsewhere; both converge fast there.
#include "pointcal/solver/chi_square.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace pointcal::solver {
namespace {

constexpr int kMaxTerms = 100000;
constexpr double kEpsilon = 1e-15;

// log of x^a e^-x / Gamma(a): the prefactor both forms share.
double log_prefactor(double a, double x) { return a * std::log(x) - x - std::lgamma(a); }

// P(a, x) = prefactor * sum_n x^n / (a (a+1) ... (a+n)).
double lower_series(double a, double x) {
  double term = 1.0 / a, sum = term;
  for (int n = 1; n < kMaxTerms; ++n) {
    term *= x / (a + n);
    sum += term;
    if (std::abs(term) < std::abs(sum) * kEpsilon) break;
  }
  return sum * std::exp(log_prefactor(a, x));
}

// Q(a, x) = prefactor / (x + 1 - a - 1 (1 - a) / (x + 3 - a - ...)).
double upper_fraction(double a, double x) {
  const double tiny = std::numeric_limits<double>::min() / kEpsilon;
  double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
  for (int n = 1; n < kMaxTerms; ++n) {
    const double an = -n * (n - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < kEpsilon) break;
  }
  return std::exp(log_prefactor(a, x)) * h;
}

}  // namespace

double chi_square_upper_tail(double chi2, double dof) {
  if (!(dof > 0) || !std::isfinite(dof))
    throw std::invalid_argument("chi-square: degrees of freedom must be a finite number > 0, got " + std::to_string(dof));
  if (!(chi2 >= 0) || !std::isfinite(chi2))
    throw std::invalid_argument("chi-square: the statistic must be a finite number >= 0, got " + std::to_string(chi2));
  if (chi2 == 0) return 1.0;
  const double a = 0.5 * dof, x = 0.5 * chi2;
  if (x < a + 1.0) return 1.0 - lower_series(a, x);
  return upper_fraction(a, x);
}

}  // namespace pointcal::solver
