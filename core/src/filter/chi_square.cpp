#include "lapnav/core/filter/chi_square.hpp"

#include <cmath>
#include <numbers>

namespace lapnav::core {

double chi_square_cdf(double x, int dof) {
  if (!(x > 0)) return 0;
  switch (dof) {
    case 1: return std::erf(std::sqrt(x / 2));
    case 2: return -std::expm1(-x / 2);
    default: return std::erf(std::sqrt(x / 2)) - std::sqrt(2 * x / std::numbers::pi) * std::exp(-x / 2);
  }
}

double chi_square_quantile(double p, int dof) {
  double lo = 0, hi = 1;
  while (chi_square_cdf(hi, dof) < p && hi < 1e4) hi *= 2;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (chi_square_cdf(mid, dof) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace lapnav::core
