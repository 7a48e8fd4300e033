#include "lapnav/core/filter/pose_filter.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "lapnav/core/filter/chi_square.hpp"
#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::core {
namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;
constexpr double kMaxCoordinateMm = 1e6;  // no tracker measures a kilometre away
constexpr double kUnitTolerance = 1e-2;   // |q| - 1 beyond this is not a rotation
constexpr double kPinnedVariance = 1e-12; // 5-DOF roll: defined by convention, not measured

double seconds(std::int64_t ns) { return static_cast<double>(ns) * 1e-9; }

// F and Q of the per-axis linear model with N states (2: CV, 3: CA), eq. in the header.
template <int N>
void linear_model(double dt, double q, Eigen::Matrix<double, N, N>& F, Eigen::Matrix<double, N, N>& Q) {
  const double d2 = dt * dt, d3 = d2 * dt;
  if constexpr (N == 2) {
    F << 1, dt, 0, 1;
    Q << d3 / 3, d2 / 2, d2 / 2, dt;
  } else {
    const double d4 = d3 * dt, d5 = d4 * dt;
    F << 1, dt, d2 / 2, 0, 1, dt, 0, 0, 1;
    Q << d5 / 20, d4 / 8, d3 / 6, d4 / 8, d3 / 3, d2 / 2, d3 / 6, d2 / 2, dt;
  }
  Q *= q;
}

template <int N>
void predict_position(Eigen::Matrix3d& x, Eigen::Matrix3d& P, double dt, double q) {
  Eigen::Matrix<double, N, N> F, Q;
  linear_model<N>(dt, q, F, Q);
  x.leftCols<N>() = (x.leftCols<N>() * F.transpose()).eval();
  auto p = P.topLeftCorner<N, N>();
  const Eigen::Matrix<double, N, N> next = F * p * F.transpose() + Q;
  p = 0.5 * (next + next.transpose());
}

// Scalar measurement of p per axis with variance r: Joseph form on the shared covariance.
template <int N>
void update_position(Eigen::Matrix3d& x, Eigen::Matrix3d& P, const Eigen::Vector3d& z, double r) {
  auto p = P.topLeftCorner<N, N>();
  const double s = p(0, 0) + r;
  const Eigen::Matrix<double, N, 1> k = p.col(0) / s;
  const Eigen::Vector3d innovation = z - x.col(0);
  x.leftCols<N>() += innovation * k.transpose();
  Eigen::Matrix<double, N, N> ikh = Eigen::Matrix<double, N, N>::Identity();
  ikh.col(0) -= k;
  const Eigen::Matrix<double, N, N> next = ikh * p * ikh.transpose() + (r * k) * k.transpose();
  p = 0.5 * (next + next.transpose());
}

// Orientation update with an M-dim residual of the first M error components (H = [I_M 0]).
template <int M>
void update_rotation(Eigen::Quaterniond& q, Eigen::Vector3d& w, Mat6& P, const Eigen::Matrix<double, M, 1>& r,
                     const Eigen::LLT<Eigen::Matrix<double, M, M>>& s_llt, double var) {
  const Eigen::Matrix<double, 6, M> k = s_llt.solve(P.topRows<M>()).transpose();  // P H^T S^-1
  const Eigen::Matrix<double, 6, 1> dx = k * r;
  // Joseph form (I-KH) P (I-KH)^T + K R K^T with H = [I_M 0] and R = var I, in blocks: A = (I-KH) P
  // is P less K times P's first M rows; A (I-KH)^T + var K K^T is A less (A's first M columns
  // less var K) times K^T.
  const Mat6 a = P - k * P.topRows<M>();
  Mat6 next = a - (a.leftCols<M>() - var * k) * k.transpose();
  // Reset to the injected nominal: G = I - [dtheta/2]x on the attitude block.
  const Eigen::Vector3d dtheta = dx.head<3>();
  const Eigen::Matrix3d g = Eigen::Matrix3d::Identity() - 0.5 * skew(dtheta);
  next.topRows<3>() = (g * next.topRows<3>()).eval();
  next.leftCols<3>() = (next.leftCols<3>() * g.transpose()).eval();
  P = 0.5 * (next + next.transpose());
  q = (q * so3_exp(dtheta)).normalized();
  w += dx.tail<3>();
}

bool valid_orientation(const Eigen::Quaterniond& q) {
  return q.coeffs().allFinite() && std::abs(q.norm() - 1.0) < kUnitTolerance;
}

}  // namespace

double PoseFilter::Manoeuvre::needed(double innovation_sq_per_dof, double s_predicted, double q_used) const {
  // Covariance matching (Mehra 1972): the scale at which the predicted innovation variance
  // would equal the one observed, q_used being this step's (scaled) process-noise share of it.
  if (!(q_used > 0)) return scale;
  return scale + (innovation_sq_per_dof - s_predicted) * scale / q_used;
}

void PoseFilter::Manoeuvre::accepted(double need, bool significant, const PoseFilterConfig& c) {
  const double decayed = scale * std::exp(-1.0 / std::max(c.manoeuvre_memory, 1e-9));
  scale = std::clamp(significant ? std::max(decayed, need) : decayed, 1.0, c.manoeuvre_max_scale);
  run_max = 1.0;
}

void PoseFilter::Manoeuvre::rejected(double need) { run_max = std::max(run_max, need); }

void PoseFilter::Manoeuvre::confirmed(const PoseFilterConfig& c) {
  scale = std::clamp(std::max(scale, run_max), 1.0, c.manoeuvre_max_scale);
  run_max = 1.0;
}

std::string_view to_string(UpdateOutcome o) {
  switch (o) {
    case UpdateOutcome::accepted: return "accepted";
    case UpdateOutcome::initialised: return "initialised";
    case UpdateOutcome::rejected_gate: return "rejected_gate";
    case UpdateOutcome::out_of_order: return "out_of_order";
    case UpdateOutcome::duplicate: return "duplicate";
    case UpdateOutcome::invalid: return "invalid";
    case UpdateOutcome::no_pose: return "no_pose";
  }
  return "?";
}

PoseFilter::PoseFilter(const PoseFilterConfig& config)
    : config_(config), base_q_p_(base_position_q(config)), base_q_r_(base_rotation_q(config)) {
  const double p = std::clamp(config_.gate_probability, 1e-6, 1.0);
  gate_position_ = p >= 1.0 ? INFINITY : chi_square_quantile(p, 3);
  gate_rotation_ = p >= 1.0 ? INFINITY : chi_square_quantile(p, config_.five_dof ? 2 : 3);
  significant_position_ = chi_square_quantile(config_.manoeuvre_significance, 3);
  significant_rotation_ = chi_square_quantile(config_.manoeuvre_significance, config_.five_dof ? 2 : 3);
}

double PoseFilter::position_q() const {
  return base_q_p_ * manoeuvre_p_.scale;
}

double PoseFilter::rotation_q() const {
  return base_q_r_ * manoeuvre_r_.scale;
}

double PoseFilter::base_position_q(const PoseFilterConfig& c) {
  if (c.position_process_noise) return *c.position_process_noise;
  const double wn = 2 * std::numbers::pi * c.responsiveness_hz;
  const double r_density = c.position_sigma_mm * c.position_sigma_mm / c.nominal_rate_hz;
  return (c.model == MotionModel::constant_velocity ? std::pow(wn, 4) : std::pow(wn, 6)) * r_density;
}

double PoseFilter::base_rotation_q(const PoseFilterConfig& c) {
  if (c.rotation_process_noise) return *c.rotation_process_noise;
  const double wn = 2 * std::numbers::pi * c.responsiveness_hz;
  return std::pow(wn, 4) * c.rotation_sigma_rad * c.rotation_sigma_rad / c.nominal_rate_hz;
}

Eigen::Matrix3d PoseFilter::position_covariance() const {
  if (config_.model == MotionModel::constant_velocity) {
    Eigen::Matrix3d p = Eigen::Matrix3d::Zero();
    p.topLeftCorner<2, 2>() = Pp_.topLeftCorner<2, 2>();
    return p;
  }
  return Pp_;
}

void PoseFilter::initialise(const ToolSample& s, double scale) {
  have_position_ = s.has_position;
  have_orientation_ = s.has_orientation;
  x_.setZero();
  Pp_.setZero();
  if (have_position_) {
    x_.col(0) = s.position_mm;
    const double sp = config_.position_sigma_mm * scale;
    Pp_.diagonal() << sp * sp, config_.initial_speed_sigma_mm_s * config_.initial_speed_sigma_mm_s,
        config_.model == MotionModel::constant_acceleration ? 1e6 : 0.0;  // (1000 mm/s^2)^2 prior on a
  }
  w_.setZero();
  Pr_.setZero();
  if (have_orientation_) {
    q_ = canonical(s.orientation.normalized());
    const double sr = config_.rotation_sigma_rad * scale;
    const double sw = config_.initial_rate_sigma_rad_s;
    Pr_.diagonal() << sr * sr, sr * sr, sr * sr, sw * sw, sw * sw, sw * sw;
    if (config_.five_dof) finish_five_dof();
  }
  consecutive_rejections_ = 0;
  innovation_ = {};
}

void PoseFilter::reacquire(const ToolSample& s, double scale) {
  // Two-point initialisation (Bar-Shalom): the velocities come from the two rejected
  // measurements that made the run, so a real fast move is followed from here on, not
  // restarted at rest.
  const Rejected prev = rejected_;
  initialise(s, scale);
  // The run showed the model too slow for this motion: open the filter to what it needed.
  manoeuvre_p_.confirmed(config_);
  manoeuvre_r_.confirmed(config_);
  const double dt = seconds(s.t_sample_ns - prev.t_ns);
  if (dt <= 0) return;
  if (have_position_ && prev.has_position) {
    const double sp2 = std::pow(config_.position_sigma_mm * scale, 2);
    x_.col(1) = (s.position_mm - prev.position_mm) / dt;
    Pp_(1, 1) = 2 * sp2 / (dt * dt);
    Pp_(0, 1) = Pp_(1, 0) = sp2 / dt;
  }
  if (have_orientation_ && prev.has_orientation) {
    const double sr2 = std::pow(config_.rotation_sigma_rad * scale, 2);
    w_ = so3_log(prev.orientation.conjugate() * q_) / dt;
    for (int i = 0; i < 3; ++i) {
      Pr_(3 + i, 3 + i) = 2 * sr2 / (dt * dt);
      Pr_(i, 3 + i) = Pr_(3 + i, i) = sr2 / dt;
    }
    if (config_.five_dof) finish_five_dof();
  }
}

void PoseFilter::propagate(double dt) {
  q_share_p_ = q_share_r_ = 0;
  if (dt <= 0) return;
  const bool ca = config_.model == MotionModel::constant_acceleration;
  const double d3 = dt * dt * dt;
  q_share_p_ = position_q() * (ca ? d3 * dt * dt / 20 : d3 / 3);
  q_share_r_ = rotation_q() * d3 / 3;
  if (have_position_) {
    if (config_.model == MotionModel::constant_velocity) {
      predict_position<2>(x_, Pp_, dt, position_q());
    } else {
      predict_position<3>(x_, Pp_, dt, position_q());
    }
  }
  if (have_orientation_) {
    const Eigen::Vector3d step = w_ * dt;
    const Eigen::Quaterniond dq = so3_exp(step);
    q_ = (q_ * dq).normalized();
    // F P F^T for F = [R I dt; 0 I], R = exp(-w dt), in 3 x 3 blocks.
    const Eigen::Matrix3d r = dq.conjugate().toRotationMatrix();
    const double qr = rotation_q(), d2 = dt * dt;
    const auto p11 = Pr_.topLeftCorner<3, 3>(), p12 = Pr_.topRightCorner<3, 3>(), p22 = Pr_.bottomRightCorner<3, 3>();
    const Eigen::Matrix3d rp12 = r * p12;
    const Eigen::Matrix3d p12_next = rp12 + dt * p22;
    Mat6 next;
    next.topLeftCorner<3, 3>() = r * p11 * r.transpose() + dt * (rp12 + rp12.transpose()) + d2 * p22;
    next.topRightCorner<3, 3>() = p12_next;
    next.bottomLeftCorner<3, 3>() = p12_next.transpose();
    next.bottomRightCorner<3, 3>() = p22;
    next.topLeftCorner<3, 3>().diagonal().array() += qr * d2 * dt / 3;
    next.topRightCorner<3, 3>().diagonal().array() += qr * d2 / 2;
    next.bottomLeftCorner<3, 3>().diagonal().array() += qr * d2 / 2;
    next.bottomRightCorner<3, 3>().diagonal().array() += qr * dt;
    Pr_ = 0.5 * (next + next.transpose());
    if (config_.five_dof) finish_five_dof();
  }
}

void PoseFilter::finish_five_dof() {
  // Keep only the swing about the coil axis; carry the body rate into the new body frame.
  const Eigen::Quaterniond swing = swing_about(q_, Eigen::Vector3d::UnitZ());
  const Eigen::Quaterniond twist = swing.conjugate() * q_;
  q_ = swing;
  w_ = twist * w_;
  w_.z() = 0;
  for (int i : {2, 5}) {
    Pr_.row(i).setZero();
    Pr_.col(i).setZero();
    Pr_(i, i) = kPinnedVariance;
  }
}

UpdateOutcome PoseFilter::update(const ToolSample& s) {
  const std::int64_t t = s.t_sample_ns;
  if (!s.has_pose() || (!s.has_position && !s.has_orientation)) {
    ++counters_.no_pose;
    return UpdateOutcome::no_pose;
  }
  const bool bad_position = s.has_position && !(s.position_mm.allFinite() &&
                                                s.position_mm.cwiseAbs().maxCoeff() < kMaxCoordinateMm);
  const bool bad_orientation = s.has_orientation && !valid_orientation(s.orientation);
  const bool bad_quality = s.quality && !(std::isfinite(*s.quality) && *s.quality >= 0);
  if (bad_position || bad_orientation || bad_quality) {
    ++counters_.invalid;
    return UpdateOutcome::invalid;
  }
  if (initialised() && t < t_ns_) {
    ++counters_.out_of_order;
    return UpdateOutcome::out_of_order;
  }
  if (initialised() && t == t_ns_ && (!s.has_position || s.position_mm == last_position_) &&
      (!s.has_orientation || s.orientation.coeffs() == last_orientation_)) {
    ++counters_.duplicate;
    return UpdateOutcome::duplicate;
  }
  last_position_ = s.position_mm;
  last_orientation_ = s.orientation.coeffs();

  const double scale = std::max(1.0, s.quality.value_or(0.0) / config_.quality_reference_mm);
  const std::uint8_t sample_flags = (s.status == ToolStatus::partial ? kPosePartial : 0) |
                                    (s.clock_suspect ? kPoseClockSuspect : 0);
  const bool gap = initialised() && t - t_ns_ > config_.reinit_gap_ns;
  // A sample with a part the filter has not yet seen (orientation after position-only) starts over.
  const bool new_parts = initialised() && ((s.has_position && !have_position_) || (s.has_orientation && !have_orientation_));
  if (!initialised() || gap || new_parts) {
    if (gap) ++counters_.reinit_after_gap;
    initialise(s, scale);
    t_ns_ = t;
    flags_ = sample_flags | (counters_.initialised > 0 ? kPoseReinitialised : 0);
    ++counters_.initialised;
    return UpdateOutcome::initialised;
  }

  propagate(seconds(t - t_ns_));
  t_ns_ = t;

  // Innovations and their gates, before touching the state.
  const double sp = config_.position_sigma_mm * scale, sr = config_.rotation_sigma_rad * scale;
  const double rp = sp * sp, rr = sr * sr;
  bool pass = true;
  innovation_ = {};
  Eigen::Vector3d rot_residual = Eigen::Vector3d::Zero();
  if (s.has_position && have_position_) {
    innovation_.position_nis = (s.position_mm - x_.col(0)).squaredNorm() / (Pp_(0, 0) + rp);
    innovation_.position_dof = 3;
    pass = pass && innovation_.position_nis <= gate_position_;
  }
  Eigen::LLT<Eigen::Matrix3d> s3;
  Eigen::LLT<Eigen::Matrix2d> s2;
  if (s.has_orientation && have_orientation_) {
    const Eigen::Quaterniond meas = s.orientation.normalized();
    if (config_.five_dof) {
      // The rotation vector taking e_z to the measured coil axis, in the body frame.
      const Eigen::Vector3d b = q_.conjugate() * (meas * Eigen::Vector3d::UnitZ());
      const Eigen::Vector3d axis = Eigen::Vector3d::UnitZ().cross(b);
      const double sin_a = axis.norm(), angle = std::atan2(sin_a, b.z());
      rot_residual = sin_a > 1e-12 ? Eigen::Vector3d(axis * (angle / sin_a)) : Eigen::Vector3d::Zero();
      if (sin_a <= 1e-12 && b.z() < 0) rot_residual.x() = std::numbers::pi;  // exactly opposite
      s2.compute(Pr_.topLeftCorner<2, 2>() + rr * Eigen::Matrix2d::Identity());
      innovation_.rotation_nis = rot_residual.head<2>().dot(s2.solve(rot_residual.head<2>()));
      innovation_.rotation_dof = 2;
    } else {
      rot_residual = so3_log(q_.conjugate() * meas);
      s3.compute(Pr_.topLeftCorner<3, 3>() + rr * Eigen::Matrix3d::Identity());
      innovation_.rotation_nis = rot_residual.dot(s3.solve(rot_residual));
      innovation_.rotation_dof = 3;
    }
    pass = pass && innovation_.rotation_nis <= gate_rotation_;
  }
  // What process-noise scale each innovation asks for (the header's "Manoeuvres").
  double need_p = manoeuvre_p_.scale, need_r = manoeuvre_r_.scale;
  if (innovation_.position_dof > 0)
    need_p = manoeuvre_p_.needed((s.position_mm - x_.col(0)).squaredNorm() / 3, Pp_(0, 0) + rp, q_share_p_);
  if (innovation_.rotation_dof == 3) {
    need_r = manoeuvre_r_.needed(rot_residual.squaredNorm() / 3, Pr_.topLeftCorner<3, 3>().trace() / 3 + rr, q_share_r_);
  } else if (innovation_.rotation_dof == 2) {
    need_r = manoeuvre_r_.needed(rot_residual.head<2>().squaredNorm() / 2,
                                 Pr_.topLeftCorner<2, 2>().trace() / 2 + rr, q_share_r_);
  }
  if (!pass) {
    manoeuvre_p_.rejected(need_p);
    manoeuvre_r_.rejected(need_r);
    if (++consecutive_rejections_ >= config_.reinit_after_rejections) {
      ++counters_.reinit_after_rejections;
      reacquire(s, scale);
      flags_ = sample_flags | kPoseReinitialised;
      ++counters_.initialised;
      return UpdateOutcome::initialised;
    }
    ++counters_.rejected_gate;
    rejected_ = {t, s.has_position, s.has_orientation, s.position_mm, canonical(s.orientation.normalized())};
    flags_ = sample_flags | kPoseRejected;
    return UpdateOutcome::rejected_gate;
  }
  consecutive_rejections_ = 0;
  manoeuvre_p_.accepted(need_p, innovation_.position_nis > significant_position_, config_);
  manoeuvre_r_.accepted(need_r, innovation_.rotation_nis > significant_rotation_, config_);
  if (s.has_position && have_position_) {
    if (config_.model == MotionModel::constant_velocity) {
      update_position<2>(x_, Pp_, s.position_mm, rp);
    } else {
      update_position<3>(x_, Pp_, s.position_mm, rp);
    }
  }
  if (s.has_orientation && have_orientation_) {
    if (config_.five_dof) {
      update_rotation<2>(q_, w_, Pr_, Eigen::Vector2d(rot_residual.head<2>()), s2, rr);
      finish_five_dof();
    } else {
      update_rotation<3>(q_, w_, Pr_, rot_residual, s3, rr);
    }
  }
  flags_ = sample_flags;
  ++counters_.accepted;
  return UpdateOutcome::accepted;
}

FilteredPose PoseFilter::state() const {
  FilteredPose out;
  out.t_ns = t_ns_;
  out.has_position = have_position_;
  out.has_orientation = have_orientation_;
  out.flags = flags_;
  out.T_field_sensor = {canonical(q_), x_.col(0)};
  out.velocity_mm_s = x_.col(1);
  out.angular_velocity_rad_s = w_;
  out.position_sigma_mm = std::sqrt(Pp_(0, 0));
  out.rotation_sigma_rad = std::sqrt(Pr_.topLeftCorner<3, 3>().trace() / 3);
  return out;
}

PoseAnswer PoseFilter::predict(std::int64_t t) const {
  PoseAnswer a;
  if (!initialised()) {
    a.reason = NoPose::not_initialised;
    return a;
  }
  if (t < t_ns_) {
    a.reason = NoPose::before_oldest;  // the filter keeps only its newest state; ask the history
    return a;
  }
  if (t - t_ns_ > config_.horizon_ns) {
    a.reason = NoPose::not_yet;
    return a;
  }
  a.pose = extrapolate(state(), t);
  if (t == t_ns_) return a;
  const double dt = seconds(t - t_ns_), d2 = dt * dt, d3 = d2 * dt;
  const bool ca = config_.model == MotionModel::constant_acceleration;
  if (have_position_) {
    if (ca) {
      a.pose.T_field_sensor.translation_mm += 0.5 * d2 * x_.col(2);
      a.pose.velocity_mm_s += dt * x_.col(2);
    }
    // Only the p-p element of F P F^T + Q is needed for the reported sigma.
    double ppp = Pp_(0, 0) + 2 * dt * Pp_(0, 1) + d2 * Pp_(1, 1) + position_q() * (ca ? d2 * d3 / 20 : d3 / 3);
    if (ca) ppp += d2 * Pp_(0, 2) + d3 * Pp_(1, 2) + 0.25 * d2 * d2 * Pp_(2, 2);
    a.pose.position_sigma_mm = std::sqrt(ppp);
  }
  if (have_orientation_) {
    if (config_.five_dof) a.pose.T_field_sensor.rotation = swing_about(a.pose.T_field_sensor.rotation, Eigen::Vector3d::UnitZ());
    // Trace of the attitude block of F P F^T + Q: R P11 R^T keeps P11's trace, the cross
    // terms are 2 dt tr(R P12).
    const Eigen::Matrix3d r = so3_exp(-dt * w_).toRotationMatrix();
    const double cross = (r.array() * Pr_.topRightCorner<3, 3>().transpose().array()).sum();
    const double tr = Pr_.topLeftCorner<3, 3>().trace() + 2 * dt * cross + d2 * Pr_.bottomRightCorner<3, 3>().trace() +
                      rotation_q() * d3;
    a.pose.rotation_sigma_rad = std::sqrt(tr / 3);
  }
  return a;
}

}  // namespace lapnav::core
