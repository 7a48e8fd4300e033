// The fixed-lag smoother in the pose history (fixed_lag_smoother.hpp): against the batch
// solution of the same linear model, against the simulator's truth as the render thread asks
// (at frame times, with the samples that have arrived by then), across track restarts, and on
// stiff and extreme noise ratios.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "lapnav/core/filter/pose_filter.hpp"
#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/core/time/pose_history.hpp"
#include "lapnav/sim/sample_stream.hpp"

namespace lapnav::core {
namespace {

constexpr std::int64_t kMs = 1'000'000;

ToolSample sample_at(std::int64_t t, const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  ToolSample s;
  s.set_tool_name("0A");
  s.t_sample_ns = t;
  s.status = ToolStatus::ok;
  s.has_position = s.has_orientation = true;
  s.position_mm = p;
  s.orientation = q;
  return s;
}

void push(PoseHistory& h, const PoseFilter& f) {
  const FilterStep step = f.step();
  ASSERT_TRUE(h.push(f.state(), &step));
}

// The minimiser of the whole model's negative log-likelihood for one scalar coordinate measured
// at every step: prior N(m0, P0) on the first state, x_k = F x_k-1 + w (w ~ N(0, Q)), z_k = x_k[0]
// + v (v ~ N(0, r)) for k >= 1. Dense normal equations: the answer the smoother must reproduce.
Eigen::MatrixXd batch_solution(int N, const std::vector<double>& z, double dt, double q, double r,
                               const Eigen::VectorXd& m0, const Eigen::MatrixXd& P0) {
  const int n = static_cast<int>(z.size());
  Eigen::MatrixXd F = Eigen::MatrixXd::Identity(N, N), Q(N, N);
  F(0, 1) = dt;
  if (N == 3) {
    F(0, 2) = dt * dt / 2, F(1, 2) = dt;
    Q << std::pow(dt, 5) / 20, std::pow(dt, 4) / 8, std::pow(dt, 3) / 6, std::pow(dt, 4) / 8, std::pow(dt, 3) / 3,
        dt * dt / 2, std::pow(dt, 3) / 6, dt * dt / 2, dt;
  } else {
    Q << std::pow(dt, 3) / 3, dt * dt / 2, dt * dt / 2, dt;
  }
  Q *= q;
  const Eigen::MatrixXd Qi = Q.inverse();
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(N * n, N * n);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(N * n);
  A.topLeftCorner(N, N) += P0.inverse();
  b.head(N) += P0.inverse() * m0;
  for (int k = 1; k < n; ++k) {
    // (x_k - F x_k-1)^T Qi (x_k - F x_k-1): blocks of [x_k-1; x_k] with D = [-F I].
    Eigen::MatrixXd D(N, 2 * N);
    D << -F, Eigen::MatrixXd::Identity(N, N);
    A.block(N * (k - 1), N * (k - 1), 2 * N, 2 * N) += D.transpose() * Qi * D;
    A(N * k, N * k) += 1 / r;
    b(N * k) += z[k] / r;
  }
  const Eigen::VectorXd x = A.ldlt().solve(b);
  return Eigen::Map<const Eigen::MatrixXd>(x.data(), N, n);
}

// A plain Kalman filter (no gate, no manoeuvre scale) so that the batch solution is its model's.
PoseFilterConfig plain(MotionModel model) {
  PoseFilterConfig c;
  c.model = model;
  c.gate_probability = 1.0;
  c.manoeuvre_max_scale = 1.0;
  c.position_process_noise = model == MotionModel::constant_velocity ? 400.0 : 4e6;
  c.rotation_process_noise = 0.05;
  c.smoothing_steps = 64;
  return c;
}

class SmootherAgainstBatch : public ::testing::TestWithParam<MotionModel> {};

TEST_P(SmootherAgainstBatch, ReproducesTheBatchSolutionOfTheSameModel) {
  // Position along each axis, and rotation about a fixed axis (where Exp and Log are exact, so
  // the error-state filter is the linear one), both against the dense batch solution.
  const PoseFilterConfig c = plain(GetParam());
  const int N = c.model == MotionModel::constant_velocity ? 2 : 3;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, 1);
  const int n = 16;
  const double dt = 0.025;
  std::vector<Eigen::Vector3d> positions;
  std::vector<double> angles;
  for (int k = 0; k < n; ++k) {
    const double t = k * dt;
    positions.push_back(Eigen::Vector3d(40 * std::sin(3 * t), -25 * t * t, 10 * std::cos(5 * t)) +
                        c.position_sigma_mm * Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    angles.push_back(0.8 * std::sin(4 * t) + c.rotation_sigma_rad * noise(rng));
  }
  PoseFilter f(c);
  PoseHistory h(64, 100 * kMs, c.smoothing_steps);
  for (int k = 0; k < n; ++k) {
    const std::int64_t t = static_cast<std::int64_t>(k) * 25 * kMs;
    ASSERT_NE(f.update(sample_at(t, positions[k], so3_exp({0, 0, angles[k]}))), UpdateOutcome::rejected_gate);
    push(h, f);
  }
  Eigen::VectorXd m0 = Eigen::VectorXd::Zero(N);
  Eigen::MatrixXd P0 = Eigen::MatrixXd::Zero(N, N);
  P0(0, 0) = c.position_sigma_mm * c.position_sigma_mm, P0(1, 1) = std::pow(c.initial_speed_sigma_mm_s, 2);
  if (N == 3) P0(2, 2) = 1e6;
  std::vector<Eigen::MatrixXd> position_batch;
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<double> z;
    for (const auto& p : positions) z.push_back(p[axis]);
    m0(0) = z[0];
    position_batch.push_back(
        batch_solution(N, z, dt, *c.position_process_noise, c.position_sigma_mm * c.position_sigma_mm, m0, P0));
  }
  Eigen::VectorXd r0 = Eigen::VectorXd::Zero(2);
  r0(0) = angles[0];
  Eigen::MatrixXd R0 = Eigen::MatrixXd::Zero(2, 2);
  R0(0, 0) = c.rotation_sigma_rad * c.rotation_sigma_rad, R0(1, 1) = std::pow(c.initial_rate_sigma_rad_s, 2);
  const Eigen::MatrixXd rotation_batch =
      batch_solution(2, angles, dt, *c.rotation_process_noise, c.rotation_sigma_rad * c.rotation_sigma_rad, r0, R0);

  double worst_p = 0, worst_v = 0, worst_angle = 0, worst_rate = 0, moved = 0;
  for (int k = 0; k + 1 < n; ++k) {
    const auto a = h.at(static_cast<std::int64_t>(k) * 25 * kMs);  // the state itself (u = 0)
    ASSERT_TRUE(a.ok());
    for (int axis = 0; axis < 3; ++axis) {
      worst_p = std::max(worst_p, std::abs(a.pose.T_field_sensor.translation_mm[axis] - position_batch[axis](0, k)));
      worst_v = std::max(worst_v, std::abs(a.pose.velocity_mm_s[axis] - position_batch[axis](1, k)));
    }
    const Eigen::Vector3d rv = so3_log(a.pose.T_field_sensor.rotation);
    worst_angle = std::max(worst_angle, std::abs(rv.z() - rotation_batch(0, k)) + rv.head<2>().norm());
    worst_rate = std::max(worst_rate, std::abs(a.pose.angular_velocity_rad_s.z() - rotation_batch(1, k)));
    moved = std::max(moved, std::abs(a.pose.T_field_sensor.translation_mm.x() - positions[k].x()));
  }
  EXPECT_LT(worst_p, 1e-9);
  EXPECT_LT(worst_v, 1e-7);
  EXPECT_LT(worst_angle, 1e-12);
  EXPECT_LT(worst_rate, 1e-9);
  EXPECT_GT(moved, 0.05);  // the smoothed states are not the measurements
}

INSTANTIATE_TEST_SUITE_P(Models, SmootherAgainstBatch,
                         ::testing::Values(MotionModel::constant_velocity, MotionModel::constant_acceleration),
                         [](const auto& p) { return p.param == MotionModel::constant_velocity ? "cv" : "ca"; });

struct FrameErrors {
  double position_rms = 0, rotation_rms = 0;
  int unsound = 0;  // answers not finite, or not a unit quaternion
};

// The render thread's view: a frame every 40 ms at a time between samples, asked for once the
// sample `later` steps after it has arrived (two, on the liver scene: capture to render is
// 60 ms). Errors against the stream's truth, RMS over the frames.
FrameErrors frame_errors(const sim::SampleStreamConfig& sc, PoseFilterConfig fc, int smoothing_steps, int later = 2) {
  fc.smoothing_steps = smoothing_steps;
  const sim::SampleStream stream(sc);
  PoseFilter f(fc);
  PoseHistory h(256, fc.horizon_ns, smoothing_steps);
  double sum_p = 0, sum_r = 0;
  int frames = 0, unsound = 0;
  std::int64_t next_frame = stream.t_ns(80) + 3 * kMs;
  for (std::uint64_t i = 0; i < 2400; ++i) {
    const sim::StreamSample s = stream.at(i);
    (void)f.update(s.sample);
    const FilterStep step = f.step();
    (void)h.push(f.state(), &step);
    // Every frame whose `later`-th sample this is.
    while (i >= 80 && next_frame < stream.t_ns(i - later + 1) && next_frame >= stream.t_ns(i - later)) {
      const auto a = h.at(next_frame);
      unsound += a.ok() && !(a.pose.T_field_sensor.is_finite() && a.pose.velocity_mm_s.allFinite() &&
                             a.pose.angular_velocity_rad_s.allFinite() &&
                             std::abs(a.pose.T_field_sensor.rotation.norm() - 1) < 1e-9);
      if (a.ok() && !a.pose.flags) {
        const Pose truth = stream.truth_at(next_frame);
        sum_p += (a.pose.T_field_sensor.translation_mm - truth.translation_mm).squaredNorm();
        const Eigen::Quaterniond qa = a.pose.T_field_sensor.rotation, qt = truth.rotation;
        // 5-DOF: only the coil axis is known.
        sum_r += sc.five_dof
                     ? std::pow(std::acos(std::clamp((qa * Eigen::Vector3d::UnitZ()).dot(qt * Eigen::Vector3d::UnitZ()),
                                                     -1.0, 1.0)),
                                2)
                     : std::pow(angle_between(qa, qt), 2);
        ++frames;
      }
      next_frame += 40 * kMs;
    }
  }
  EXPECT_GT(frames, 1000);
  return {std::sqrt(sum_p / frames), std::sqrt(sum_r / frames), unsound};
}

struct Motion {
  const char* name;
  double speed;  // sim::SampleStreamConfig::motion_speed
  bool five_dof;
};

class SmootherAgainstTruth : public ::testing::TestWithParam<Motion> {};

TEST_P(SmootherAgainstTruth, FramesDrawnWithTwoLaterSamplesAreCloserToTheTruth) {
  sim::SampleStreamConfig sc;
  sc.seed = 11;
  sc.motion_speed = GetParam().speed;
  sc.five_dof = GetParam().five_dof;
  PoseFilterConfig fc;
  fc.five_dof = sc.five_dof;
  const FrameErrors filtered = frame_errors(sc, fc, 0), smoothed = frame_errors(sc, fc, 8);
  // The ratios measured: a laparoscope's 0.78 (position) and 0.79 (rotation); 5-DOF 0.78 and
  // 0.80; the emulators' faster motion 0.69 and 0.69.
  EXPECT_LT(smoothed.position_rms, 0.85 * filtered.position_rms)
      << filtered.position_rms << " " << smoothed.position_rms;
  EXPECT_LT(smoothed.rotation_rms, 0.85 * filtered.rotation_rms)
      << filtered.rotation_rms << " " << smoothed.rotation_rms;
  // No later sample, no smoothing: the frame's pose is the filter's.
  const FrameErrors none_later_off = frame_errors(sc, fc, 0, 0), none_later_on = frame_errors(sc, fc, 8, 0);
  EXPECT_DOUBLE_EQ(none_later_on.position_rms, none_later_off.position_rms);
  EXPECT_DOUBLE_EQ(none_later_on.rotation_rms, none_later_off.rotation_rms);
}

INSTANTIATE_TEST_SUITE_P(Motions, SmootherAgainstTruth,
                         ::testing::Values(Motion{"laparoscope", 0.4, false}, Motion{"coil_5dof", 0.4, true},
                                           Motion{"emulator", 1.0, false}),
                         [](const auto& p) { return std::string(p.param.name); });

TEST(FixedLagSmoother, NothingIsSmoothedAcrossAMoveTheFilterRestartedFor) {
  // The tool held still, then moved 30 mm between two samples and held there: the filter
  // starts a candidate at the move and confirms it. The candidate's start has no prediction
  // from the state before it, so nothing before the move may be smoothed with what came after.
  PoseFilterConfig c;
  PoseFilter f(c);
  PoseHistory smoothed(256, c.horizon_ns, 8), filtered(256, c.horizon_ns, 0);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0, c.position_sigma_mm);
  const std::int64_t move_at = 40 * 25 * kMs;
  int starts = 0;
  for (int k = 0; k < 80; ++k) {
    const std::int64_t t = static_cast<std::int64_t>(k) * 25 * kMs;
    const Eigen::Vector3d p =
        Eigen::Vector3d(t < move_at ? 0.0 : 30.0, 0, 0) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    starts += f.update(sample_at(t, p, Eigen::Quaterniond::Identity())) == UpdateOutcome::initialised;
    const FilterStep step = f.step();
    ASSERT_TRUE(smoothed.push(f.state(), &step));
    ASSERT_TRUE(filtered.push(f.state()));
  }
  ASSERT_EQ(f.counters().reacquisitions_confirmed, 1u);
  ASSERT_EQ(starts, 2);  // the first sample and the candidate
  double worst_before = 0;
  for (std::int64_t t = 10 * 25 * kMs; t < move_at; t += 5 * kMs) {
    const auto a = smoothed.at(t);
    ASSERT_TRUE(a.ok());
    worst_before = std::max(worst_before, a.pose.T_field_sensor.translation_mm.norm());
  }
  EXPECT_LT(worst_before, 0.5);  // still at the origin (the noise is 0.29 mm per axis)
  // The last pose before the restart is the filter's own (its chain ends there).
  const std::int64_t last_before = move_at - 25 * kMs;
  EXPECT_EQ(smoothed.at(last_before).pose.T_field_sensor.translation_mm,
            filtered.at(last_before).pose.T_field_sensor.translation_mm);
}

TEST(FixedLagSmoother, AChainBrokenByTrackOrStepIndexIsNotSmoothedAcross) {
  // After a restart the new track's prior covariance is zero, so its gain alone would keep the
  // states before it unsmoothed. Here the later steps keep their non-zero priors and only the
  // track or the step index says the chain is broken: the state before the break must be the
  // filter's own, where the unbroken chain smooths it.
  PoseFilterConfig c;
  PoseFilter f(c);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, c.position_sigma_mm);
  std::vector<FilteredPose> states;
  std::vector<FilterStep> steps;
  for (int k = 0; k < 30; ++k) {
    const std::int64_t t = static_cast<std::int64_t>(k) * 25 * kMs;
    const Eigen::Vector3d p = Eigen::Vector3d(0.05 * static_cast<double>(t / kMs), 0, 0) +
                              Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    (void)f.update(sample_at(t, p, Eigen::Quaterniond::Identity()));
    states.push_back(f.state());
    steps.push_back(f.step());
  }
  constexpr std::size_t kBreak = 20;  // the chain breaks between this step and the next
  for (std::size_t i = kBreak; i < steps.size(); ++i) {
    ASSERT_TRUE(follows(steps[i - 1], steps[i])) << i;  // one track throughout
    ASSERT_GT(steps[i].P_prior(0, 0), 0.0) << i;
  }
  const auto at_break = [&](const std::function<void(FilterStep&)>& change) {
    PoseHistory h(64, c.horizon_ns, 8);
    for (std::size_t i = 0; i < steps.size(); ++i) {
      FilterStep s = steps[i];
      if (i > kBreak) change(s);
      EXPECT_TRUE(h.push(states[i], &s));
    }
    return h.at(steps[kBreak].t_ns).pose.T_field_sensor.translation_mm;
  };
  const Eigen::Vector3d filtered = states[kBreak].T_field_sensor.translation_mm;
  EXPECT_GT((at_break([](FilterStep&) {}) - filtered).norm(), 1e-3);  // unbroken: smoothed
  EXPECT_EQ(at_break([](FilterStep& s) { s.track += 1; }), filtered);
  EXPECT_EQ(at_break([](FilterStep& s) { s.index += 1; }), filtered);
}

TEST(FixedLagSmoother, StiffAndExtremeNoiseRatiosStayFiniteAndNoWorseThanTheFilter) {
  // Process noise from 1e-12 to 1e12 times the steady-state one for 2 Hz, both models, 6-DOF and
  // 5-DOF: every smoothed answer is finite with a unit quaternion, and over the run the
  // smoothed frames are no further from the truth than the filter's (within 2 %).
  sim::SampleStreamConfig sc;
  sc.seed = 5;
  sc.motion_speed = 0.4;
  for (const MotionModel model : {MotionModel::constant_velocity, MotionModel::constant_acceleration})
    for (const bool five_dof : {false, true})
      for (const double ratio : {1e-12, 1e-6, 1.0, 1e6, 1e12}) {
        sc.five_dof = five_dof;
        PoseFilterConfig fc;
        fc.model = model;
        fc.five_dof = five_dof;
        fc.position_process_noise = ratio * (model == MotionModel::constant_velocity ? 52.0 : 8.3e3);
        fc.rotation_process_noise = ratio * 5.5e-3;
        const FrameErrors off = frame_errors(sc, fc, 0), on = frame_errors(sc, fc, 8);
        SCOPED_TRACE(testing::Message() << (model == MotionModel::constant_velocity ? "cv" : "ca")
                                        << (five_dof ? " 5-DOF" : " 6-DOF") << " ratio " << ratio);
        ASSERT_EQ(on.unsound, 0);
        ASSERT_TRUE(std::isfinite(on.position_rms) && std::isfinite(on.rotation_rms));
        EXPECT_LE(on.position_rms, 1.02 * off.position_rms + 1e-9) << off.position_rms;
        EXPECT_LE(on.rotation_rms, 1.02 * off.rotation_rms + 1e-12) << off.rotation_rms;
      }
}

}  // namespace
}  // namespace lapnav::core

namespace lapnav::core {
namespace {

TEST(FixedLagSmoother, ASpikeAsAFreshTracksSecondSampleIsNeverDrawn) {
  // At a start the velocity is unknown, so the filter takes a 10 mm spike as the second sample
  // and confirms the track with it. The frames are drawn at their capture time once the
  // samples after it have arrived (two here, as on the liver scene): the third sample is gated,
  // its flag reaches every frame between the spike and it, and the smoothing across the spike
  // pulls nothing drawn away from the truth.
  for (int later = 1; later <= 3; ++later)
    for (int seed = 1; seed <= 20; ++seed) {
      PoseFilterConfig c;
      PoseFilter f(c);
      PoseHistory h(256, c.horizon_ns, c.smoothing_steps);
      std::mt19937_64 rng(static_cast<std::uint64_t>(seed));
      std::normal_distribution<double> noise(0, c.position_sigma_mm);
      std::uniform_real_distribution<double> direction(-1, 1);
      const Eigen::Vector3d spike = 10 * Eigen::Vector3d(direction(rng), direction(rng), direction(rng)).normalized();
      double worst_drawn = 0;
      int drawn = 0;
      for (int k = 0; k < 40; ++k) {
        const std::int64_t t = static_cast<std::int64_t>(k) * 25 * kMs;
        Eigen::Vector3d p(noise(rng), noise(rng), noise(rng));  // the tool still at the origin
        if (k == 1) p += spike;
        (void)f.update(sample_at(t, p, Eigen::Quaterniond::Identity()));
        push(h, f);
        if (k < later) continue;
        // Frames captured between the sample `later` steps back and the next one.
        for (std::int64_t tf = t - later * 25 * kMs; tf < t - (later - 1) * 25 * kMs; tf += kMs) {
          const auto a = h.at(tf);
          if (!a.ok() || a.pose.flags) continue;
          ++drawn;
          worst_drawn = std::max(worst_drawn, a.pose.T_field_sensor.translation_mm.norm());
        }
      }
      SCOPED_TRACE(testing::Message() << "seed " << seed << ", " << later << " later samples");
      EXPECT_GT(drawn, 600);  // the overlay comes back after the start
      // Never near the spike: 1.3 mm at worst here, the candidate's two-point start on 0.29 mm
      // noise per axis; the spike drawn at half its size would be 5 mm off.
      EXPECT_LT(worst_drawn, 3.0);
    }
}

}  // namespace
}  // namespace lapnav::core
