#pragma once
// Chi-square distribution for the innovation gate (a squared Mahalanobis distance of a k-dim
// Gaussian innovation is chi-square with k degrees of freedom, k = 1..3) and the learned
// noise's sums of squared residuals (measurement_noise.hpp, k up to a few dozen). The CDF in
// closed form; the quantile inverts it by bisection.
namespace lapnav::core {

double chi_square_cdf(double x, int dof);       // dof >= 1, up to about 100
double chi_square_quantile(double p, int dof);  // p in (0, 1); x with cdf(x) = p

}  // namespace lapnav::core
