#include "lapnav/core/filter/fixed_lag_smoother.hpp"

#include <Eigen/Cholesky>

#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::core {
namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;

// x_k|m for the first N position states of every axis (rows): x_k + (x_k+1|m - x_k+1|k) C^T, with
// C^T = (P_k+1|k)^-1 F P_k (the covariances are symmetric).
template <int N>
bool smooth_position(const FilterStep& k, const FilterStep& next, double dt, const Eigen::Matrix3d& x_next,
                     Eigen::Matrix3d& x) {
  Eigen::Matrix<double, N, N> F = Eigen::Matrix<double, N, N>::Identity();
  F(0, 1) = dt;
  if constexpr (N == 3) F(0, 2) = dt * dt / 2, F(1, 2) = dt;
  const Eigen::Matrix<double, N, N> Ct = next.P_prior.topLeftCorner<N, N>().ldlt().solve(F * k.P.topLeftCorner<N, N>());
  x.leftCols<N>() = k.x.leftCols<N>() + (x_next.leftCols<N>() - next.x_prior.leftCols<N>()) * Ct;
  return Ct.allFinite();
}

}  // namespace

bool follows(const FilterStep& earlier, const FilterStep& later) {
  return earlier.track != 0 && later.track == earlier.track && later.index == earlier.index + 1 &&
         later.t_ns >= earlier.t_ns && later.position_states == earlier.position_states &&
         later.has_orientation == earlier.has_orientation;
}

SmoothedState filtered_state(const FilterStep& s) { return {s.x, s.q, s.w}; }

std::optional<SmoothedState> smooth_back(const FilterStep& k, const FilterStep& next,
                                         const SmoothedState& next_smoothed) {
  const double dt = static_cast<double>(next.t_ns - k.t_ns) * 1e-9;
  SmoothedState out = filtered_state(k);
  bool finite = true;
  if (k.position_states == 3) {
    finite = smooth_position<3>(k, next, dt, next_smoothed.x, out.x);
  } else if (k.position_states == 2) {
    finite = smooth_position<2>(k, next, dt, next_smoothed.x, out.x);
  }
  if (k.has_orientation) {
    Mat6 F = Mat6::Identity();
    F.topLeftCorner<3, 3>() = so3_exp(-dt * k.w).toRotationMatrix();
    F.topRightCorner<3, 3>().diagonal().setConstant(dt);
    const Mat6 Ct = next.Pr_prior.ldlt().solve(F * k.Pr);
    Eigen::Matrix<double, 6, 1> difference;
    difference << so3_log(next.q_prior.conjugate() * next_smoothed.q), next_smoothed.w - next.w_prior;
    if (k.five_dof) difference(2) = difference(5) = 0;  // roll is a convention, not an estimate
    const Eigen::Matrix<double, 6, 1> correction = Ct.transpose() * difference;
    finite = finite && correction.allFinite();
    out.q = (k.q * so3_exp(correction.head<3>())).normalized();
    out.w = k.w + correction.tail<3>();
    if (k.five_dof) {  // as the filter's finish_five_dof: the swing, the rate in its body frame
      const Eigen::Quaterniond swing = swing_about(out.q, Eigen::Vector3d::UnitZ());
      out.w = (swing.conjugate() * out.q) * out.w;
      out.w.z() = 0;
      out.q = swing;
    }
  }
  if (!finite || !out.x.allFinite() || !out.q.coeffs().allFinite() || !out.w.allFinite()) return std::nullopt;
  return out;
}

void apply(const SmoothedState& s, const FilterStep& step, FilteredPose& pose) {
  if (step.position_states > 0) {
    pose.T_field_sensor.translation_mm = s.x.col(0);
    pose.velocity_mm_s = s.x.col(1);
  }
  if (step.has_orientation) {
    pose.T_field_sensor.rotation = canonical(s.q);
    pose.angular_velocity_rad_s = s.w;
  }
}

}  // namespace lapnav::core
