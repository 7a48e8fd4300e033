#include "lapnav/core/filter/chi_square.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace lapnav::core {

double chi_square_cdf(double x, int dof) {
  if (!(x > 0)) return 0;
  // The regularised lower incomplete gamma function P(k/2, x/2) in closed form:
  //   even k: 1 - e^(-x/2) sum_(j < k/2) (x/2)^j / j!
  //   odd k:  erf(sqrt(x/2)) - sqrt(2x/pi) e^(-x/2) sum_(j <= (k-3)/2) x^j / (1 * 3 * ... * (2j+1))
  double term = 1, sum = 0;
  if (dof % 2 == 0) {
    for (int j = 0; j < dof / 2; ++j) sum += term, term *= x / 2 / (j + 1);
    return std::clamp(1 - std::exp(-x / 2) * sum, 0.0, 1.0);
  }
  for (int j = 0; j <= (dof - 3) / 2; ++j) sum += term, term *= x / (2 * j + 3);
  return std::clamp(std::erf(std::sqrt(x / 2)) - std::sqrt(2 * x / std::numbers::pi) * std::exp(-x / 2) * sum, 0.0,
                    1.0);
}

double chi_square_quantile(double p, int dof) {
  double lo = 0, hi = 1;
  while (chi_square_cdf(hi, dof) < p && hi < 1e5) hi *= 2;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (chi_square_cdf(mid, dof) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace lapnav::core
