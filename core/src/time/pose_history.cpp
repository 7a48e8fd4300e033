#include "lapnav/core/time/pose_history.hpp"

#include <algorithm>

#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::core {

PoseHistory::PoseHistory(std::size_t capacity, std::int64_t horizon_ns, int smoothing_steps)
    : ring_(std::max<std::size_t>(capacity, 2)),
      steps_(smoothing_steps > 0 ? ring_.size() : 0),
      smoothing_steps_(std::max(smoothing_steps, 0)),
      horizon_ns_(horizon_ns) {}

bool PoseHistory::push(const FilteredPose& s, const FilterStep* step) {
  if (count_ > 0 && s.t_ns < item(count_ - 1).t_ns) {
    ++refused_;
    return false;
  }
  std::size_t slot = start_;
  if (count_ < ring_.size()) {
    slot = (start_ + count_++) % ring_.size();
  } else {
    start_ = (start_ + 1) % ring_.size();
  }
  ring_[slot] = s;
  if (!steps_.empty()) {
    if (step) {
      steps_[slot] = *step;
    } else {
      steps_[slot].track = 0;  // nothing to smooth with
    }
  }
  return true;
}

void PoseHistory::smooth(std::size_t k, FilteredPose& s0, FilteredPose& s1) const {
  if (steps_.empty()) return;
  // The chain of the track's steps from k on, at most smoothing_steps past k + 1.
  std::size_t last = k;
  const std::size_t limit = std::min(count_ - 1, k + 1 + static_cast<std::size_t>(smoothing_steps_));
  while (last < limit && follows(step(last), step(last + 1))) ++last;
  if (last == k) return;
  SmoothedState smoothed = filtered_state(step(last));
  for (std::size_t i = last; i-- > k;) {
    const auto back = smooth_back(step(i), step(i + 1), smoothed);
    if (!back) return;  // not finite: the filtered states stand
    smoothed = *back;
    if (i == k + 1) apply(smoothed, step(i), s1);
  }
  apply(smoothed, step(k), s0);
}

bool PoseHistory::push_missing(std::int64_t t_ns, std::uint8_t flags) {
  FilteredPose mark;
  mark.t_ns = t_ns;
  mark.flags = flags;
  return push(mark);
}

PoseAnswer PoseHistory::at(std::int64_t t) const {
  PoseAnswer a;
  if (count_ == 0) {
    a.reason = NoPose::not_initialised;
    return a;
  }
  if (t < item(0).t_ns) {
    a.reason = NoPose::before_oldest;
    return a;
  }
  const FilteredPose& newest = item(count_ - 1);
  if (t >= newest.t_ns) {
    if (is_missing(newest)) {
      a.reason = NoPose::tool_missing;
      a.pose.flags = newest.flags;
    } else if (t - newest.t_ns > horizon_ns_) {
      a.reason = NoPose::not_yet;
    } else {
      a.pose = extrapolate(newest, t);
    }
    return a;
  }
  // Binary search for the first state later than t: states k-1 <= t < k.
  std::size_t lo = 0, hi = count_ - 1;
  while (lo < hi) {
    const std::size_t mid = (lo + hi) / 2;
    if (item(mid).t_ns > t) {
      hi = mid;
    } else {
      lo = mid + 1;
    }
  }
  FilteredPose s0 = item(lo - 1), s1 = item(lo);
  if (is_missing(s0) || is_missing(s1)) {
    a.reason = NoPose::tool_missing;
    a.pose.flags = (is_missing(s0) ? s0 : s1).flags;
    return a;
  }
  smooth(lo - 1, s0, s1);
  const double h = static_cast<double>(s1.t_ns - s0.t_ns) * 1e-9;
  const double u = static_cast<double>(t - s0.t_ns) * 1e-9 / h;
  // Cubic Hermite basis on [0, 1]; velocities scaled by the interval.
  const double u2 = u * u, u3 = u2 * u;
  const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2, h11 = u3 - u2;
  FilteredPose& p = a.pose;
  p = s0;
  p.t_ns = t;
  p.predicted = false;
  p.flags = s0.flags | s1.flags;
  p.has_position = s0.has_position && s1.has_position;
  p.has_orientation = s0.has_orientation && s1.has_orientation;
  p.T_field_sensor.translation_mm = h00 * s0.T_field_sensor.translation_mm + h10 * h * s0.velocity_mm_s +
                                    h01 * s1.T_field_sensor.translation_mm + h11 * h * s1.velocity_mm_s;
  p.velocity_mm_s = (1 - u) * s0.velocity_mm_s + u * s1.velocity_mm_s;
  // Rotation: the same Hermite curve in the tangent space at s0, q = q0 Exp(r(u)), with r(0) = 0,
  // r(1) = Log(q0^-1 q1) = theta, r'(0) = w0 and r'(1) = Jr(theta)^-1 w1 ~ w1 + theta x w1 / 2
  // (body rates; the right Jacobian to first order). Slerp's error on a turning scope, about
  // alpha h^2 / 8, is 0.02 deg at 5 rad/s^2 and 40 Hz: 0.2 px at f = 560 px.
  const Eigen::Vector3d theta = so3_log(s0.T_field_sensor.rotation.conjugate() * s1.T_field_sensor.rotation);
  const Eigen::Vector3d& w0 = s0.angular_velocity_rad_s;
  const Eigen::Vector3d w1 = s1.angular_velocity_rad_s + 0.5 * theta.cross(s1.angular_velocity_rad_s);
  p.T_field_sensor.rotation =
      canonical(s0.T_field_sensor.rotation * so3_exp(h10 * h * w0 + h01 * theta + h11 * h * w1));
  p.angular_velocity_rad_s = (1 - u) * s0.angular_velocity_rad_s + u * s1.angular_velocity_rad_s;
  p.position_sigma_mm = std::max(s0.position_sigma_mm, s1.position_sigma_mm);
  p.rotation_sigma_rad = std::max(s0.rotation_sigma_rad, s1.rotation_sigma_rad);
  return a;
}

}  // namespace lapnav::core
