#pragma once
// Chi-square distribution for the innovation gate: a squared Mahalanobis distance of a k-dim
// Gaussian innovation is chi-square with k degrees of freedom. Closed forms for k = 1, 2, 3
// (the only dimensions a pose measurement has); the quantile inverts the CDF by bisection.
namespace lapnav::core {

double chi_square_cdf(double x, int dof);       // dof in 1..3
double chi_square_quantile(double p, int dof);  // p in (0, 1); x with cdf(x) = p

}  // namespace lapnav::core
