#pragma once
// Per-tool pose filter (docs/architecture.md "The real-time loop": ToolSample -> filter.update -> history).
//
// Position: linear Kalman filter, per axis, state [p, v] (constant velocity, white acceleration
// of spectral density q_p) or [p, v, a] (constant acceleration, white jerk). F, Q, H and R are
// all (N x N matrix) (x) I_3 when the measurement noise is isotropic, so the covariance stays
// P (x) I_3 and one N x N covariance serves the three axes exactly. Discrete Q for step dt:
//   CV: q_p [dt^3/3 dt^2/2; dt^2/2 dt]
//   CA: q_p [dt^5/20 dt^4/8 dt^3/6; dt^4/8 dt^3/3 dt^2/2; dt^3/6 dt^2/2 dt]
//
// Orientation: error-state (multiplicative) Kalman filter on SO(3). Nominal state q
// (rotation of T_field_sensor) and body angular velocity w; error state [dtheta, dw] with
// q_true = q * exp(dtheta), so the 6 x 6 covariance lives in the sensor's tangent space.
//   predict: q <- q * exp(w dt), F = [exp(-w dt) I dt; 0 I], Q = q_r [dt^3/3 I, dt^2/2 I; ., dt I]
//   6-DOF measurement: residual r = log(q^-1 q_meas), H = [I 0]
//   5-DOF measurement (a single coil, no roll): only the coil axis z_meas = q_meas e_z counts;
//     r = the (x, y) part of the rotation vector taking e_z to q^-1 z_meas, H = [I_2 0 0 0 0];
//     roll is not a state: after each step the nominal is reduced to its swing about the body
//     z axis (NDI's own convention, qz = 0) and the roll rows of P are pinned.
//   inject: q <- q * exp(dtheta), w <- w + dw; reset P <- G P G^T with G = I - [dtheta/2]x.
// Every update is in Joseph form, P = (I-KH) P (I-KH)^T + K R K^T, then symmetrised, so P stays
// symmetric positive definite for noise ratios from 1e-12 to 1e12.
//
// Noise. Measurement: sigma = sigma_0 * max(quality / quality_reference, rho), on position and
// rotation alike (NDI's quality is the RMS fit error of the coil model in mm). rho >= 1 is the
// tool's learned noise over the configured one (measurement_noise.hpp), capped at
// noise_max_ratio; 1 until learned or with learn_noise off. It learns from every valid
// sample, not only those the gate accepts, so that noise far above the configured, which the
// gate would refuse, is learned all the same. The learned noise is the tool's
// noise here and now, as a hand-set sigma_0 would be: it scales the process noise derived
// from responsiveness by rho^2 too, so that responsiveness keeps its meaning (a process noise
// given directly stays as given). The quality value, one sample's, scales only R.
// Process: one setting per tool, responsiveness_hz = f. A steady-state CV Kalman filter fed
// at rate 1/T is a 2nd-order loop (damping 1/sqrt 2) with natural frequency
// w_n = (q / (sigma^2 T))^(1/4) (CA: (q / (sigma^2 T))^(1/6)), so f sets
//   q = (2 pi f)^4 sigma^2 T  (CV),  q = (2 pi f)^6 sigma^2 T  (CA).
// Higher f follows motion with less lag and passes more jitter. q_p, q_r may be given directly.
//
// Manoeuvres: a hand tool is still for seconds, then moves fast, and no single process noise
// suits both. Q is multiplied by a scale s >= 1 found by covariance matching (Mehra 1972):
// the s at which this step's predicted innovation variance equals the one observed. It rises
// at once on an accepted innovation beyond the manoeuvre_significance quantile, and on a
// re-acquisition to what the rejected run asked for; otherwise it decays by e every
// manoeuvre_memory samples back to 1 (full smoothing). Rejected samples alone never open the
// filter, so a spike cannot widen the gate for the next one.
//
// Gate: the squared Mahalanobis distance of each innovation (position, 3 dof; orientation, 3 or
// 2 dof) against the chi-square quantile for gate_probability. A second gate holds the
// innovation against the running mean of the track's last 8 accepted innovation sizes, with
// the quantile made 3 times wider: a filter opened by a fast move accepts what the motion
// needs, not any jump. Without it, after a hand move of 150 mm in 0.4 s a 10 mm distortion
// spike was accepted, and drawn, for the next 13 samples (the scale decays slowly); with random
// hand moves and 2 % spikes, one spike in ten got through. A rejected sample leaves the state
// predicted to its time and is counted.
//
// Re-acquisition: after reinit_after_rejections rejections in a row the tool may really have
// moved faster than the model, or the run may be spikes (two distortion spikes in a row look
// like a move). The filter starts a candidate track at the measurement, with velocities from
// the last two (two-point initialisation, Bar-Shalom) and the process noise opened to what the
// run asked for, and keeps the established track. Each later sample is tried against the
// established track first: inside its gate, the run was spikes (a tool cannot leave and come
// back within a few samples), the candidate is dropped and counted as refuted, and nothing of
// the run reaches the state or the process noise. Otherwise the candidate takes it, and after
// two such samples it replaces the established track (the move is confirmed); a sample that
// fits neither starts a new candidate from the last two measurements. A gap longer than
// reinit_gap restarts the filter too. Every start (the first sample, after a gap, a candidate)
// is flagged unconfirmed until confirmed: a lone sample, good or bad, is never drawn.
// Samples older than the state, or exact repeats, are refused and counted; non-finite or
// non-unit input never enters the state.
#include <cstdint>
#include <optional>
#include <string>

#include "lapnav/core/filter/filtered_pose.hpp"
#include "lapnav/core/filter/fixed_lag_smoother.hpp"
#include "lapnav/core/filter/measurement_noise.hpp"
#include "lapnav/core/tool_sample.hpp"

namespace lapnav::core {

enum class MotionModel : std::uint8_t { constant_velocity, constant_acceleration };

struct PoseFilterConfig {
  MotionModel model = MotionModel::constant_velocity;
  double responsiveness_hz = 2.0;                // see the header comment; bench/ sweeps it
  double nominal_rate_hz = 40.0;                 // the tracker's update rate (Aurora: 40 Hz)
  std::optional<double> position_process_noise;  // q_p: mm^2/s^3 (CV) or mm^2/s^5 (CA)
  std::optional<double> rotation_process_noise;  // q_r: rad^2/s^3
  // Measurement noise per axis at nominal quality: 0.29 mm and 0.17 deg per axis make the
  // Aurora's 0.5 mm and 0.3 deg RMS (3D).
  double position_sigma_mm = 0.29;
  double rotation_sigma_rad = 0.17 * 3.14159265358979323846 / 180;
  double quality_reference_mm = 0.5;
  double gate_probability = 0.9999;          // 0 < p < 1; 1 turns the gate off
  int reinit_after_rejections = 2;           // 1 sample is a spike; 2 in a row, a candidate move
  std::int64_t reinit_gap_ns = 500'000'000;  // a gap this long restarts the filter
  std::int64_t horizon_ns = 100'000'000;     // how far past the newest sample predict() goes
  int smoothing_steps = 8;                   // the pose history's fixed-lag smoother: later states it may use (0: off)
  bool five_dof = false;                     // a single-coil sensor: no roll
  double manoeuvre_memory = 20.0;            // samples for the scale to fall by e
  double manoeuvre_significance = 0.999;     // NIS quantile that counts as "too large"
  double manoeuvre_max_scale = 1e6;          // 1 turns the adaptation off
  double initial_speed_sigma_mm_s = 300.0;   // prior on a new track's velocity
  double initial_rate_sigma_rad_s = 3.0;
  bool learn_noise = true;        // the measurement noise learned online (measurement_noise.hpp)
  double noise_window_s = 4.0;    // its median's window: shorter adapts sooner and wanders more
  double noise_max_ratio = 10.0;  // the learned sigma at most this many times sigma_0
};

enum class UpdateOutcome : std::uint8_t {
  accepted,
  initialised,    // first sample, restarted after a gap, or a candidate after repeated rejections
  rejected_gate,  // innovation too large for the model: predicted, not updated
                  // (the sample that completes a run and starts a candidate is `initialised`)
  out_of_order,   // older than the filter's state
  duplicate,      // the same time and values as the last sample
  invalid,        // NaN, infinite, absurd position or non-unit quaternion
  no_pose,        // the sample carries no pose (tool missing, out of volume)
};

struct PoseFilterCounters {
  std::uint64_t accepted = 0, initialised = 0, reinit_after_gap = 0, reinit_after_rejections = 0;
  // Candidates (counted in reinit_after_rejections) that became the track: the tool had moved;
  // and those a sample back on the established track disproved: the run was spikes.
  std::uint64_t reacquisitions_confirmed = 0, reacquisitions_refuted = 0;
  std::uint64_t rejected_gate = 0, out_of_order = 0, duplicate = 0, invalid = 0, no_pose = 0;
};

// The tool's measurement noise: as learned (empty until then, or with learn_noise off), and
// rho, the ratio the filter uses (the header's "Noise").
struct FilterNoise {
  LearnedNoise learned;
  double position_ratio = 1, rotation_ratio = 1;
};

// Normalised innovation squared of the last gated sample, for consistency checks: over a
// well-tuned run its mean is the number of degrees of freedom.
struct Innovation {
  double position_nis = 0, rotation_nis = 0;
  int position_dof = 0, rotation_dof = 0;
};

class PoseFilter {
 public:
  explicit PoseFilter(const PoseFilterConfig& config = {});

  UpdateOutcome update(const ToolSample& sample);  // uses sample.t_sample_ns
  // The state at t (t_state <= t <= t_state + horizon), or why not. const, no heap.
  PoseAnswer predict(std::int64_t t_ns) const;
  // The state at the last processed sample's time.
  FilteredPose state() const;
  // The same step as the fixed-lag smoother needs it (fixed_lag_smoother.hpp): filtered and
  // prior means and covariances, and which track it continues.
  FilterStep step() const;

  const PoseFilterCounters& counters() const { return counters_; }
  const Innovation& last_innovation() const { return innovation_; }
  const PoseFilterConfig& config() const { return config_; }
  bool initialised() const { return track_.have_position || track_.have_orientation; }
  const FilterNoise& noise() const { return noise_; }

  // Covariances, for tests and diagnostics: position per axis (N x N, top-left N used) and the
  // orientation error state [dtheta, dw].
  Eigen::Matrix3d position_covariance() const;
  Eigen::Matrix<double, 6, 6> rotation_covariance() const { return track_.Pr; }

 private:
  // Process-noise scale for manoeuvres (one for position, one for orientation).
  struct Manoeuvre {
    double scale = 1.0;
    double run_max = 1.0;  // the most a run of rejected samples asked for
    double needed(double innovation_sq_per_dof, double s_predicted, double q_used) const;
    void accepted(double need, bool significant, const PoseFilterConfig& c);
    void rejected(double need);
    void confirmed(const PoseFilterConfig& c);
  };
  // One estimate of the tool's motion. Fixed size: copying one is how a candidate is kept.
  struct Track {
    std::int64_t t_ns = 0;
    bool have_position = false, have_orientation = false;
    bool confirmed = false;  // a measurement after its start agreed with it
    Manoeuvre manoeuvre_p, manoeuvre_r;
    double q_share_p = 0, q_share_r = 0;  // the last step's process noise in the innovation variance
    // The second gate's running mean of innovation sizes per dof (NaN: none absorbed yet).
    double recent_p = NAN, recent_r = NAN;
    // Position: x columns p, v, a (a unused for CV); per-axis covariance Pp (N x N used).
    Eigen::Matrix3d x = Eigen::Matrix3d::Zero();
    Eigen::Matrix3d Pp = Eigen::Matrix3d::Zero();
    // Orientation: nominal and its error covariance.
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    Eigen::Vector3d w = Eigen::Vector3d::Zero();
    Eigen::Matrix<double, 6, 6> Pr = Eigen::Matrix<double, 6, 6>::Zero();
    // For the smoother: the track's identity, its propagations, and the last prediction.
    std::uint32_t lineage = 0, steps = 0;
    Eigen::Matrix3d x_prior = Eigen::Matrix3d::Zero(), Pp_prior = Eigen::Matrix3d::Zero();
    Eigen::Quaterniond q_prior = Eigen::Quaterniond::Identity();
    Eigen::Vector3d w_prior = Eigen::Vector3d::Zero();
    Eigen::Matrix<double, 6, 6> Pr_prior = Eigen::Matrix<double, 6, 6>::Zero();
    void keep_prior() { x_prior = x, Pp_prior = Pp, q_prior = q, w_prior = w, Pr_prior = Pr; }
  };
  // A sample against a track propagated to its time: innovations, gate, what the step needs.
  struct Check;
  static double base_position_q(const PoseFilterConfig& c);  // from responsiveness, or given
  static double base_rotation_q(const PoseFilterConfig& c);
  // The measurement noise per axis for a sample of this quality scale (the header's "Noise").
  double position_sigma(double quality_scale) const;
  double rotation_sigma(double quality_scale) const;
  double position_q(const Track& k) const;
  double rotation_q(const Track& k) const;
  Track started(const ToolSample& s, double scale, const Track& before) const;
  Track candidate(const ToolSample& s, double scale, const Track& established) const;
  void propagate(Track& k, std::int64_t t_ns) const;
  Check check(const Track& k, const ToolSample& s, double scale) const;
  void absorb(Track& k, const ToolSample& s, const Check& c) const;
  void finish_five_dof(Track& k) const;
  struct Rejected;
  // Makes a candidate at s the track, keeping `established` beside it.
  UpdateOutcome start_candidate(const ToolSample& s, double scale, const Track& established, const Rejected& measured,
                                std::uint8_t sample_flags);

  PoseFilterConfig config_;
  double base_q_p_, base_q_r_;
  double gate_position_ = 0, gate_rotation_ = 0;  // chi-square thresholds
  double significant_position_ = 0, significant_rotation_ = 0;
  PoseFilterCounters counters_;
  Innovation innovation_;
  MeasurementNoise noise_estimator_;
  FilterNoise noise_;
  double q_rho_p_ = 1, q_rho_r_ = 1;  // rho^2 where the process noise derives from it, else 1
  void learn(const ToolSample& s);    // from a sample the filter accepted
  Track track_;
  std::optional<Track> established_;                 // while track_ is a candidate: the track it may replace
  std::uint32_t tracks_started_ = 0;                 // names each new track (Track::lineage)
  static constexpr int kCandidateConfirmations = 2;  // samples the candidate must take (3 spikes in a row: 1)
  int candidate_samples_ = 0;
  int consecutive_rejections_ = 0;
  struct Rejected {  // the last measurement of the current run, for the two-point start
    std::int64_t t_ns = 0;
    bool has_position = false, has_orientation = false;
    Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
    Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  } rejected_;
  std::uint8_t flags_ = 0;
  // The last sample's values, to recognise exact repeats.
  Eigen::Vector3d last_position_ = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector4d last_orientation_ = Eigen::Vector4d::Constant(NAN);
};

std::string_view to_string(UpdateOutcome o);
// The noise in one phrase, for people: as learned and against the configured sigmas.
std::string describe(const FilterNoise& noise, const PoseFilterConfig& config);

}  // namespace lapnav::core
