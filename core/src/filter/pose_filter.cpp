#include "lapnav/core/filter/pose_filter.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "lapnav/core/filter/chi_square.hpp"
#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::core {
namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;
constexpr double kMaxCoordinateMm = 1e6;   // no tracker measures a kilometre away
constexpr double kUnitTolerance = 1e-2;    // |q| - 1 beyond this is not a rotation
constexpr double kPinnedVariance = 1e-12;  // 5-DOF roll: defined by convention, not measured
// The second gate (the header's "Gate"): the memory of its running mean of innovation sizes, in
// samples; how much wider than the chi-square quantile it is (real trackers' noise has heavier
// tails than a Gaussian: at 2x, the recorded Aurora pivoting is gated 7 times, over its test's
// limit of 4.75); and its start on a candidate, a two-point start's one-step innovation
// variance (5 sigma^2 predicted from its position and velocity, plus sigma^2 measured).
constexpr double kRecentSamples = 8;
constexpr double kRecentGateWidening = 3;
constexpr double kTwoPointInnovation = 6;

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

// The second gate: an innovation must also fit those the track has had lately, judged never
// tighter than twice the measurement variance (about the closed filter's innovation variance).
bool consistent(double var, double recent, double measurement_var, double gate_per_dof) {
  return !std::isfinite(recent) || var <= kRecentGateWidening * gate_per_dof * std::max(recent, 2 * measurement_var);
}

// The running mean of accepted innovation sizes per dof; a new track's first is its start.
void remember(double& recent, double var) {
  if (!std::isfinite(var)) return;
  recent = std::isfinite(recent) ? recent + (var - recent) / kRecentSamples : var;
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

std::string describe(const FilterNoise& noise, const PoseFilterConfig& c) {
  constexpr double kDeg = 180 / std::numbers::pi;
  char text[200];
  if (!c.learn_noise) {
    std::snprintf(text, sizeof text, "noise as configured, %.3f mm and %.3f deg per axis (learning off)",
                  c.position_sigma_mm, c.rotation_sigma_rad * kDeg);
  } else if (!noise.learned.position_sigma_mm && !noise.learned.rotation_sigma_rad) {
    std::snprintf(text, sizeof text, "noise not learned yet (it takes %.1f s of samples without gaps)",
                  c.noise_window_s / 2);
  } else {
    const auto value = [](const std::optional<double>& v, double scale, char* out, std::size_t n) {
      if (v) {
        std::snprintf(out, n, "%.3f", *v * scale);
      } else {
        std::snprintf(out, n, "--");
      }
      return out;
    };
    char p[32], r[32];
    std::snprintf(text, sizeof text,
                  "noise %s mm and %s deg per axis as learned; the filter uses %.2f and %.2f times the configured "
                  "%.3f mm and %.3f deg",
                  value(noise.learned.position_sigma_mm, 1, p, sizeof p),
                  value(noise.learned.rotation_sigma_rad, kDeg, r, sizeof r), noise.position_ratio,
                  noise.rotation_ratio, c.position_sigma_mm, c.rotation_sigma_rad * kDeg);
  }
  return text;
}

PoseFilter::PoseFilter(const PoseFilterConfig& config)
    : config_(config),
      base_q_p_(base_position_q(config)),
      base_q_r_(base_rotation_q(config)),
      noise_estimator_({.window_samples = static_cast<std::size_t>(
                            std::clamp(std::lround(config.noise_window_s * config.nominal_rate_hz), 16L, 100'000L)),
                        .max_spacing_ns = config.reinit_gap_ns,
                        .five_dof = config.five_dof}) {
  const double p = std::clamp(config_.gate_probability, 1e-6, 1.0);
  gate_position_ = p >= 1.0 ? INFINITY : chi_square_quantile(p, 3);
  gate_rotation_ = p >= 1.0 ? INFINITY : chi_square_quantile(p, config_.five_dof ? 2 : 3);
  significant_position_ = chi_square_quantile(config_.manoeuvre_significance, 3);
  significant_rotation_ = chi_square_quantile(config_.manoeuvre_significance, config_.five_dof ? 2 : 3);
}

double PoseFilter::position_q(const Track& k) const { return base_q_p_ * q_rho_p_ * k.manoeuvre_p.scale; }

double PoseFilter::rotation_q(const Track& k) const { return base_q_r_ * q_rho_r_ * k.manoeuvre_r.scale; }

double PoseFilter::position_sigma(double quality_scale) const {
  return config_.position_sigma_mm * std::max(quality_scale, noise_.position_ratio);
}

double PoseFilter::rotation_sigma(double quality_scale) const {
  return config_.rotation_sigma_rad * std::max(quality_scale, noise_.rotation_ratio);
}

void PoseFilter::learn(const ToolSample& s) {
  if (!config_.learn_noise) return;
  noise_estimator_.add(s);
  const LearnedNoise& n = noise_estimator_.learned();
  const auto ratio = [&](const std::optional<double>& sigma, double configured) {
    return sigma ? std::clamp(*sigma / configured, 1.0, std::max(config_.noise_max_ratio, 1.0)) : 1.0;
  };
  noise_ = {n, ratio(n.position_sigma_mm, config_.position_sigma_mm),
            ratio(n.rotation_sigma_rad, config_.rotation_sigma_rad)};
  q_rho_p_ = config_.position_process_noise ? 1.0 : noise_.position_ratio * noise_.position_ratio;
  q_rho_r_ = config_.rotation_process_noise ? 1.0 : noise_.rotation_ratio * noise_.rotation_ratio;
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
    p.topLeftCorner<2, 2>() = track_.Pp.topLeftCorner<2, 2>();
    return p;
  }
  return track_.Pp;
}

PoseFilter::Track PoseFilter::started(const ToolSample& s, double scale, const Track& before) const {
  Track k;
  k.t_ns = s.t_sample_ns;
  k.manoeuvre_p = before.manoeuvre_p;
  k.manoeuvre_r = before.manoeuvre_r;
  k.have_position = s.has_position;
  k.have_orientation = s.has_orientation;
  if (k.have_position) {
    k.x.col(0) = s.position_mm;
    const double sp = position_sigma(scale);
    k.Pp.diagonal() << sp * sp, config_.initial_speed_sigma_mm_s * config_.initial_speed_sigma_mm_s,
        config_.model == MotionModel::constant_acceleration ? 1e6 : 0.0;  // (1000 mm/s^2)^2 prior on a
  }
  if (k.have_orientation) {
    k.q = canonical(s.orientation.normalized());
    const double sr = rotation_sigma(scale);
    const double sw = config_.initial_rate_sigma_rad_s;
    k.Pr.diagonal() << sr * sr, sr * sr, sr * sr, sw * sw, sw * sw, sw * sw;
    if (config_.five_dof) finish_five_dof(k);
  }
  return k;
}

PoseFilter::Track PoseFilter::candidate(const ToolSample& s, double scale, const Track& established) const {
  // Two-point initialisation (Bar-Shalom): the velocities come from the last two measurements,
  // so a real fast move is followed from here on, not restarted at rest; and the process noise
  // opened to what the run asked for, as the model just failed.
  Track k = started(s, scale, established);
  k.manoeuvre_p.confirmed(config_);
  k.manoeuvre_r.confirmed(config_);
  const Rejected& prev = rejected_;
  const double dt = seconds(s.t_sample_ns - prev.t_ns);
  if (dt <= 0) return k;
  if (k.have_position && prev.has_position) {
    const double sp2 = std::pow(position_sigma(scale), 2);
    k.x.col(1) = (s.position_mm - prev.position_mm) / dt;
    k.Pp(1, 1) = 2 * sp2 / (dt * dt);
    k.Pp(0, 1) = k.Pp(1, 0) = sp2 / dt;
    k.recent_p = kTwoPointInnovation * sp2;
  }
  if (k.have_orientation && prev.has_orientation) {
    const double sr2 = std::pow(rotation_sigma(scale), 2);
    k.w = so3_log(prev.orientation.conjugate() * k.q) / dt;
    for (int i = 0; i < 3; ++i) {
      k.Pr(3 + i, 3 + i) = 2 * sr2 / (dt * dt);
      k.Pr(i, 3 + i) = k.Pr(3 + i, i) = sr2 / dt;
    }
    k.recent_r = kTwoPointInnovation * sr2;
    if (config_.five_dof) finish_five_dof(k);
  }
  return k;
}

void PoseFilter::propagate(Track& k, std::int64_t t_ns) const {
  const double dt = seconds(t_ns - k.t_ns);
  k.t_ns = t_ns;
  k.q_share_p = k.q_share_r = 0;
  ++k.steps;
  if (dt <= 0) {
    k.keep_prior();
    return;
  }
  const bool ca = config_.model == MotionModel::constant_acceleration;
  const double d3 = dt * dt * dt;
  k.q_share_p = position_q(k) * (ca ? d3 * dt * dt / 20 : d3 / 3);
  k.q_share_r = rotation_q(k) * d3 / 3;
  if (k.have_position) {
    if (ca) {
      predict_position<3>(k.x, k.Pp, dt, position_q(k));
    } else {
      predict_position<2>(k.x, k.Pp, dt, position_q(k));
    }
  }
  if (k.have_orientation) {
    const Eigen::Vector3d step = k.w * dt;
    const Eigen::Quaterniond dq = so3_exp(step);
    k.q = (k.q * dq).normalized();
    // F P F^T for F = [R I dt; 0 I], R = exp(-w dt), in 3 x 3 blocks.
    const Eigen::Matrix3d r = dq.conjugate().toRotationMatrix();
    const double qr = rotation_q(k), d2 = dt * dt;
    const auto p11 = k.Pr.topLeftCorner<3, 3>(), p12 = k.Pr.topRightCorner<3, 3>(),
               p22 = k.Pr.bottomRightCorner<3, 3>();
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
    k.Pr = 0.5 * (next + next.transpose());
    if (config_.five_dof) finish_five_dof(k);
  }
  k.keep_prior();
}

void PoseFilter::finish_five_dof(Track& k) const {
  // Keep only the swing about the coil axis; carry the body rate into the new body frame.
  const Eigen::Quaterniond swing = swing_about(k.q, Eigen::Vector3d::UnitZ());
  const Eigen::Quaterniond twist = swing.conjugate() * k.q;
  k.q = swing;
  k.w = twist * k.w;
  k.w.z() = 0;
  for (int i : {2, 5}) {
    k.Pr.row(i).setZero();
    k.Pr.col(i).setZero();
    k.Pr(i, i) = kPinnedVariance;
  }
}

struct PoseFilter::Check {
  Innovation innovation;
  bool pass = true;
  double rp = 0, rr = 0;            // measurement variances per axis
  double need_p = 1, need_r = 1;    // the process-noise scales the innovations ask for
  double var_p = NAN, var_r = NAN;  // this innovation's squared size per dof
  Eigen::Vector3d rot_residual = Eigen::Vector3d::Zero();
  Eigen::LLT<Eigen::Matrix3d> s3;
  Eigen::LLT<Eigen::Matrix2d> s2;
};

PoseFilter::Check PoseFilter::check(const Track& k, const ToolSample& s, double scale) const {
  Check c;
  const double sp = position_sigma(scale), sr = rotation_sigma(scale);
  c.rp = sp * sp, c.rr = sr * sr;
  if (s.has_position && k.have_position) {
    c.var_p = (s.position_mm - k.x.col(0)).squaredNorm() / 3;
    c.innovation.position_nis = 3 * c.var_p / (k.Pp(0, 0) + c.rp);
    c.innovation.position_dof = 3;
    c.pass = c.pass && c.innovation.position_nis <= gate_position_ &&
             consistent(c.var_p, k.recent_p, c.rp, gate_position_ / 3);
  }
  if (s.has_orientation && k.have_orientation) {
    const Eigen::Quaterniond meas = s.orientation.normalized();
    if (config_.five_dof) {
      // The rotation vector taking e_z to the measured coil axis, in the body frame.
      const Eigen::Vector3d b = k.q.conjugate() * (meas * Eigen::Vector3d::UnitZ());
      const Eigen::Vector3d axis = Eigen::Vector3d::UnitZ().cross(b);
      const double sin_a = axis.norm(), angle = std::atan2(sin_a, b.z());
      c.rot_residual = sin_a > 1e-12 ? Eigen::Vector3d(axis * (angle / sin_a)) : Eigen::Vector3d::Zero();
      if (sin_a <= 1e-12 && b.z() < 0) c.rot_residual.x() = std::numbers::pi;  // exactly opposite
      c.s2.compute(k.Pr.topLeftCorner<2, 2>() + c.rr * Eigen::Matrix2d::Identity());
      c.innovation.rotation_nis = c.rot_residual.head<2>().dot(c.s2.solve(c.rot_residual.head<2>()));
      c.innovation.rotation_dof = 2;
    } else {
      c.rot_residual = so3_log(k.q.conjugate() * meas);
      c.s3.compute(k.Pr.topLeftCorner<3, 3>() + c.rr * Eigen::Matrix3d::Identity());
      c.innovation.rotation_nis = c.rot_residual.dot(c.s3.solve(c.rot_residual));
      c.innovation.rotation_dof = 3;
    }
    const int dof = c.innovation.rotation_dof;
    c.var_r = c.rot_residual.head(dof).squaredNorm() / dof;
    c.pass = c.pass && c.innovation.rotation_nis <= gate_rotation_ &&
             consistent(c.var_r, k.recent_r, c.rr, gate_rotation_ / dof);
  }
  // What process-noise scale each innovation asks for (the header's "Manoeuvres").
  c.need_p = k.manoeuvre_p.scale, c.need_r = k.manoeuvre_r.scale;
  if (c.innovation.position_dof > 0)
    c.need_p = k.manoeuvre_p.needed((s.position_mm - k.x.col(0)).squaredNorm() / 3, k.Pp(0, 0) + c.rp, k.q_share_p);
  if (c.innovation.rotation_dof == 3) {
    c.need_r = k.manoeuvre_r.needed(c.rot_residual.squaredNorm() / 3, k.Pr.topLeftCorner<3, 3>().trace() / 3 + c.rr,
                                    k.q_share_r);
  } else if (c.innovation.rotation_dof == 2) {
    c.need_r = k.manoeuvre_r.needed(c.rot_residual.head<2>().squaredNorm() / 2,
                                    k.Pr.topLeftCorner<2, 2>().trace() / 2 + c.rr, k.q_share_r);
  }
  return c;
}

void PoseFilter::absorb(Track& k, const ToolSample& s, const Check& c) const {
  remember(k.recent_p, c.var_p);
  remember(k.recent_r, c.var_r);
  k.manoeuvre_p.accepted(c.need_p, c.innovation.position_nis > significant_position_, config_);
  k.manoeuvre_r.accepted(c.need_r, c.innovation.rotation_nis > significant_rotation_, config_);
  k.confirmed = true;
  if (s.has_position && k.have_position) {
    if (config_.model == MotionModel::constant_velocity) {
      update_position<2>(k.x, k.Pp, s.position_mm, c.rp);
    } else {
      update_position<3>(k.x, k.Pp, s.position_mm, c.rp);
    }
  }
  if (s.has_orientation && k.have_orientation) {
    if (config_.five_dof) {
      update_rotation<2>(k.q, k.w, k.Pr, Eigen::Vector2d(c.rot_residual.head<2>()), c.s2, c.rr);
      finish_five_dof(k);
    } else {
      update_rotation<3>(k.q, k.w, k.Pr, c.rot_residual, c.s3, c.rr);
    }
  }
}

UpdateOutcome PoseFilter::start_candidate(const ToolSample& s, double scale, const Track& established,
                                          const Rejected& measured, std::uint8_t sample_flags) {
  track_ = candidate(s, scale, established);
  track_.lineage = ++tracks_started_;
  established_ = established;
  candidate_samples_ = 0;
  consecutive_rejections_ = 0;
  rejected_ = measured;
  flags_ = sample_flags | kPoseReinitialised | kPoseUnconfirmed;
  ++counters_.reinit_after_rejections;
  ++counters_.initialised;
  return UpdateOutcome::initialised;
}

UpdateOutcome PoseFilter::update(const ToolSample& s) {
  const std::int64_t t = s.t_sample_ns;
  if (!s.has_pose() || (!s.has_position && !s.has_orientation)) {
    ++counters_.no_pose;
    return UpdateOutcome::no_pose;
  }
  const bool bad_position =
      s.has_position && !(s.position_mm.allFinite() && s.position_mm.cwiseAbs().maxCoeff() < kMaxCoordinateMm);
  const bool bad_orientation = s.has_orientation && !valid_orientation(s.orientation);
  const bool bad_quality = s.quality && !(std::isfinite(*s.quality) && *s.quality >= 0);
  if (bad_position || bad_orientation || bad_quality) {
    ++counters_.invalid;
    return UpdateOutcome::invalid;
  }
  if (initialised() && t < track_.t_ns) {
    ++counters_.out_of_order;
    return UpdateOutcome::out_of_order;
  }
  if (initialised() && t == track_.t_ns && (!s.has_position || s.position_mm == last_position_) &&
      (!s.has_orientation || s.orientation.coeffs() == last_orientation_)) {
    ++counters_.duplicate;
    return UpdateOutcome::duplicate;
  }
  last_position_ = s.position_mm;
  last_orientation_ = s.orientation.coeffs();
  learn(s);

  const double scale = std::max(1.0, s.quality.value_or(0.0) / config_.quality_reference_mm);
  const std::uint8_t sample_flags =
      (s.status == ToolStatus::partial ? kPosePartial : 0) | (s.clock_suspect ? kPoseClockSuspect : 0);
  const bool gap = initialised() && t - track_.t_ns > config_.reinit_gap_ns;
  // A sample with a part the filter has not yet seen (orientation after position-only) starts over.
  const bool new_parts =
      initialised() && ((s.has_position && !track_.have_position) || (s.has_orientation && !track_.have_orientation));
  if (!initialised() || gap || new_parts) {
    if (gap) ++counters_.reinit_after_gap;
    track_ = started(s, scale, track_);
    track_.lineage = ++tracks_started_;
    established_.reset();
    consecutive_rejections_ = 0;
    rejected_ = {};
    innovation_ = {};
    flags_ = sample_flags | kPoseUnconfirmed | (counters_.initialised > 0 ? kPoseReinitialised : 0);
    ++counters_.initialised;
    return UpdateOutcome::initialised;
  }

  innovation_ = {};
  const Rejected measured{t, s.has_position, s.has_orientation, s.position_mm, canonical(s.orientation.normalized())};
  if (established_) {
    // A candidate is waiting. Back inside the established track's gate, the run was spikes:
    // the tool cannot leave and return within a few samples.
    Track e = *established_;
    propagate(e, t);
    const Check back = check(e, s, scale);
    if (back.pass) {
      absorb(e, s, back);
      track_ = e;
      established_.reset();
      consecutive_rejections_ = 0;
      rejected_ = {};
      innovation_ = back.innovation;
      flags_ = sample_flags;
      ++counters_.reacquisitions_refuted;
      ++counters_.accepted;
      return UpdateOutcome::accepted;
    }
    e.manoeuvre_p.rejected(back.need_p);
    e.manoeuvre_r.rejected(back.need_r);
    *established_ = e;
    Track k = track_;
    propagate(k, t);
    const Check c = check(k, s, scale);
    innovation_ = c.innovation;
    if (c.pass) {
      absorb(k, s, c);
      track_ = k;
      rejected_ = measured;
      if (++candidate_samples_ >= kCandidateConfirmations) {  // the move is confirmed
        established_.reset();
        ++counters_.reacquisitions_confirmed;
      }
      flags_ = sample_flags | (established_ ? kPoseUnconfirmed : 0);
      ++counters_.accepted;
      return UpdateOutcome::accepted;
    }
    // Neither: the tool is still moving away, faster than the candidate; start another from
    // the last two measurements.
    return start_candidate(s, scale, e, measured, sample_flags);
  }

  Track next = track_;
  propagate(next, t);
  const Check c = check(next, s, scale);
  innovation_ = c.innovation;
  if (c.pass) {
    absorb(next, s, c);
    track_ = next;
    consecutive_rejections_ = 0;
    rejected_ = {};
    flags_ = sample_flags;
    ++counters_.accepted;
    return UpdateOutcome::accepted;
  }
  next.manoeuvre_p.rejected(c.need_p);
  next.manoeuvre_r.rejected(c.need_r);
  if (++consecutive_rejections_ >= config_.reinit_after_rejections)
    return start_candidate(s, scale, next, measured, sample_flags);
  track_ = next;
  rejected_ = measured;
  flags_ = sample_flags | kPoseRejected | (track_.confirmed ? 0 : kPoseUnconfirmed);
  ++counters_.rejected_gate;
  return UpdateOutcome::rejected_gate;
}

FilteredPose PoseFilter::state() const {
  FilteredPose out;
  out.t_ns = track_.t_ns;
  out.has_position = track_.have_position;
  out.has_orientation = track_.have_orientation;
  out.flags = flags_;
  out.T_field_sensor = {canonical(track_.q), track_.x.col(0)};
  out.velocity_mm_s = track_.x.col(1);
  out.angular_velocity_rad_s = track_.w;
  out.position_sigma_mm = std::sqrt(track_.Pp(0, 0));
  out.rotation_sigma_rad = std::sqrt(track_.Pr.topLeftCorner<3, 3>().trace() / 3);
  return out;
}

FilterStep PoseFilter::step() const {
  FilterStep s;
  const Track& k = track_;
  s.track = k.lineage, s.index = k.steps, s.t_ns = k.t_ns;
  s.position_states = !k.have_position ? 0 : config_.model == MotionModel::constant_velocity ? 2 : 3;
  s.has_orientation = k.have_orientation;
  s.five_dof = config_.five_dof;
  s.x = k.x, s.P = k.Pp, s.x_prior = k.x_prior, s.P_prior = k.Pp_prior;
  s.q = k.q, s.q_prior = k.q_prior, s.w = k.w, s.w_prior = k.w_prior;
  s.Pr = k.Pr, s.Pr_prior = k.Pr_prior;
  return s;
}

PoseAnswer PoseFilter::predict(std::int64_t t) const {
  PoseAnswer a;
  if (!initialised()) {
    a.reason = NoPose::not_initialised;
    return a;
  }
  if (t < track_.t_ns) {
    a.reason = NoPose::before_oldest;  // the filter keeps only its newest state; ask the history
    return a;
  }
  if (t - track_.t_ns > config_.horizon_ns) {
    a.reason = NoPose::not_yet;
    return a;
  }
  a.pose = extrapolate(state(), t);
  if (t == track_.t_ns) return a;
  const double dt = seconds(t - track_.t_ns), d2 = dt * dt, d3 = d2 * dt;
  const bool ca = config_.model == MotionModel::constant_acceleration;
  const Track& k = track_;
  if (k.have_position) {
    if (ca) {
      a.pose.T_field_sensor.translation_mm += 0.5 * d2 * k.x.col(2);
      a.pose.velocity_mm_s += dt * k.x.col(2);
    }
    // Only the p-p element of F P F^T + Q is needed for the reported sigma.
    double ppp = k.Pp(0, 0) + 2 * dt * k.Pp(0, 1) + d2 * k.Pp(1, 1) + position_q(k) * (ca ? d2 * d3 / 20 : d3 / 3);
    if (ca) ppp += d2 * k.Pp(0, 2) + d3 * k.Pp(1, 2) + 0.25 * d2 * d2 * k.Pp(2, 2);
    a.pose.position_sigma_mm = std::sqrt(ppp);
  }
  if (k.have_orientation) {
    if (config_.five_dof)
      a.pose.T_field_sensor.rotation = swing_about(a.pose.T_field_sensor.rotation, Eigen::Vector3d::UnitZ());
    // Trace of the attitude block of F P F^T + Q: R P11 R^T keeps P11's trace, the cross
    // terms are 2 dt tr(R P12).
    const Eigen::Matrix3d r = so3_exp(-dt * k.w).toRotationMatrix();
    const double cross = (r.array() * k.Pr.topRightCorner<3, 3>().transpose().array()).sum();
    const double tr = k.Pr.topLeftCorner<3, 3>().trace() + 2 * dt * cross +
                      d2 * k.Pr.bottomRightCorner<3, 3>().trace() + rotation_q(k) * d3;
    a.pose.rotation_sigma_rad = std::sqrt(tr / 3);
  }
  return a;
}

}  // namespace lapnav::core
