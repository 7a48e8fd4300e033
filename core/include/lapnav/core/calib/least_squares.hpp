#pragma once
// Levenberg-Marquardt on a manifold, for the calibrations' refinements: minimises the squared
// norm of residual(state) over states reached by retract(state, delta), delta in R^dims, with a
// central-difference Jacobian (steps h). Stops when a step no longer lowers the cost by more
// than `tolerance` relative to it, or after `iterations`.
#include <Eigen/Dense>
#include <algorithm>

namespace lapnav::core::calib {

// The residual's Jacobian at `state` in the retraction's coordinates, by central differences.
template <class State, class Residual, class Retract>
Eigen::MatrixXd numeric_jacobian(const State& state, const Eigen::VectorXd& h, const Residual& residual,
                                 const Retract& retract, Eigen::Index rows) {
  Eigen::MatrixXd j(rows, h.size());
  for (Eigen::Index k = 0; k < h.size(); ++k) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(h.size());
    d(k) = h(k);
    j.col(k) = (residual(retract(state, d)) - residual(retract(state, -d))) / (2 * h(k));
  }
  return j;
}

template <class State, class Residual, class Retract>
State levenberg_marquardt(State state, const Eigen::VectorXd& h, const Residual& residual, const Retract& retract,
                          int iterations = 30, double tolerance = 1e-14) {
  double lambda = 1e-6;
  Eigen::VectorXd r = residual(state);
  for (int it = 0; it < iterations; ++it) {
    const Eigen::MatrixXd j = numeric_jacobian(state, h, residual, retract, r.size());
    const Eigen::MatrixXd jtj = j.transpose() * j;
    const Eigen::VectorXd g = j.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::MatrixXd damped = jtj;
      damped.diagonal() *= 1 + lambda;
      const State next = retract(state, -damped.ldlt().solve(g));
      const Eigen::VectorXd r1 = residual(next);
      if (r1.squaredNorm() <= r.squaredNorm()) {
        improved = true;
        const bool converged = r.squaredNorm() - r1.squaredNorm() < tolerance * (1 + r.squaredNorm());
        state = next, r = r1;
        lambda = std::max(1e-9, lambda / 10);
        if (converged) return state;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  return state;
}

}  // namespace lapnav::core::calib
