// The pose filter against simulated truth (an Aurora-like stream: 40 Hz, 0.5 mm and 0.3 deg
// RMS, optional 5 mm spikes), and the stiff and extreme catalogue of docs/testing.md.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "filter_streams.hpp"
#include "lapnav/core/filter/chi_square.hpp"
#include "lapnav/core/filter/pose_filter.hpp"
#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/sim/sample_stream.hpp"

namespace lapnav::core {
namespace {

constexpr double kDeg = std::numbers::pi / 180;
constexpr std::int64_t kMs = 1'000'000;
using testing_streams::expect_sound;
using testing_streams::kLaparoscope;
using testing_streams::Rms;
using testing_streams::run_stream;
using testing_streams::StreamRun;

TEST(ChiSquare, QuantilesMatchTables) {
  EXPECT_NEAR(chi_square_quantile(0.95, 1), 3.841459, 1e-5);
  EXPECT_NEAR(chi_square_quantile(0.99, 2), 9.210340, 1e-5);
  EXPECT_NEAR(chi_square_quantile(0.95, 3), 7.814728, 1e-5);
  EXPECT_NEAR(chi_square_quantile(0.9999, 3), 21.10751, 1e-4);
  // The learned noise's sums of squares (measurement_noise.hpp): 10 and 15 degrees of freedom.
  EXPECT_NEAR(chi_square_quantile(0.999, 10), 29.58830, 1e-4);
  EXPECT_NEAR(chi_square_quantile(0.999, 15), 37.69730, 1e-4);
  EXPECT_NEAR(chi_square_quantile(0.5, 15), 14.33886, 1e-4);
  EXPECT_NEAR(chi_square_cdf(7.3, 10), 0.3031480, 1e-6);
  EXPECT_NEAR(chi_square_cdf(7.3, 15), 0.0512160, 1e-6);
}

TEST(PoseFilter, ReducesErrorAgainstTruthOnAnAuroraLikeStream) {
  const StreamRun r = run_stream({.seed = 3, .motion_speed = kLaparoscope}, {}, 4000);
  // Raw: 0.5 mm and 0.3 deg RMS by construction.
  EXPECT_NEAR(r.raw.position(), 0.5, 0.03);
  EXPECT_NEAR(r.raw.rotation(), 0.3 * kDeg, 0.02 * kDeg);
  EXPECT_LT(r.filtered.position(), 0.65 * r.raw.position()) << r.filtered.position();
  EXPECT_LT(r.filtered.rotation(), 0.7 * r.raw.rotation()) << r.filtered.rotation() / kDeg;
  // Plausible motion is gated no more often than the gate's 1e-4 false-alarm rate allows
  // (two gates, 4000 samples: 0.8 expected).
  EXPECT_LE(r.counters.rejected_gate, 4u);
  EXPECT_EQ(r.counters.initialised, 1u);
  // Consistency: the normalised innovations average about their degrees of freedom.
  EXPECT_NEAR(r.mean_nis_position, 3.0, 0.75);
  EXPECT_NEAR(r.mean_nis_rotation, 3.0, 0.75);
}

// Effective lag: the time shift that best aligns the filtered track with the truth.
double effective_lag_s(const sim::SampleStream& stream, const std::vector<Eigen::Vector3d>& filtered) {
  double best = INFINITY, best_lag = 0;
  for (int lag_ms = -20; lag_ms <= 40; ++lag_ms) {
    double e = 0;
    for (std::size_t i = 40; i < filtered.size(); ++i)
      e += (filtered[i] - stream.truth_at(stream.t_ns(i) - lag_ms * kMs).translation_mm).squaredNorm();
    if (e < best) best = e, best_lag = lag_ms * 1e-3;
  }
  return best_lag;
}

TEST(PoseFilter, HalvesTheJitterWithinFiveMillisecondsOfLag) {
  PoseFilterConfig c;
  c.responsiveness_hz = 1.2;
  // Jitter: a still tool, so all of the error is noise.
  const sim::SampleStream still({.seed = 3, .motion_speed = 0.0});
  const StreamRun r = run_stream(still.config(), c, 4000);
  EXPECT_LT(r.filtered.position(), 0.5 * r.raw.position());
  EXPECT_LT(r.filtered.rotation(), 0.5 * r.raw.rotation());
  // Lag: the same filter on the moving stream.
  const sim::SampleStream moving({.seed = 3, .motion_speed = kLaparoscope});
  PoseFilter f(c);
  std::vector<Eigen::Vector3d> track;
  for (int i = 0; i < 4000; ++i) {
    (void)f.update(moving.at(static_cast<std::uint64_t>(i)).sample);
    track.push_back(f.state().T_field_sensor.translation_mm);
  }
  EXPECT_LE(std::abs(effective_lag_s(moving, track)), 0.005);
}

TEST(PoseFilter, ConstantAccelerationModelAlsoReducesJitter) {
  const StreamRun r =
      run_stream({.seed = 4, .motion_speed = kLaparoscope}, {.model = MotionModel::constant_acceleration}, 4000);
  EXPECT_LT(r.filtered.position(), 0.7 * r.raw.position());
  EXPECT_EQ(r.counters.rejected_gate, 0u);
}

TEST(PoseFilter, GateRejectsDistortionSpikesAndNothingElse) {
  // 2 % spikes: over 20,000 samples some come two or three in a row, which look like a move.
  const sim::SampleStreamConfig sc{.seed = 5, .motion_speed = kLaparoscope, .jump_probability = 0.02};
  const sim::SampleStream stream(sc);
  PoseFilter f;
  int spikes = 0, rejected_spikes = 0, rejected_other = 0, runs = 0, pairs = 0;
  Rms during, drawable;
  double worst_drawable_mm = 0;
  for (std::uint64_t i = 0; i < 20000; ++i) {
    const auto s = stream.at(i);
    const UpdateOutcome o = f.update(s.sample);
    if (i < 40) continue;
    const FilteredPose state = f.state();
    // What the overlay would draw: a state with neither flag. No spike, alone or in a run, reaches it.
    if (!(state.flags & (kPoseRejected | kPoseUnconfirmed))) {
      drawable.add(state.T_field_sensor, s.truth);
      worst_drawable_mm =
          std::max(worst_drawable_mm, (state.T_field_sensor.translation_mm - s.truth.translation_mm).norm());
    }
    const bool spike = s.jump && !stream.at(i - 1).jump && !stream.at(i + 1).jump;
    runs += s.jump && stream.at(i - 1).jump && !stream.at(i - 2).jump;
    pairs += s.jump && stream.at(i - 1).jump && !stream.at(i - 2).jump && !stream.at(i + 1).jump;
    if (spike) {
      ++spikes;
      rejected_spikes += o == UpdateOutcome::rejected_gate;
      during.add(state.T_field_sensor, s.truth);
      EXPECT_TRUE(state.flags & kPoseRejected) << i;
    } else if (!s.jump) {
      rejected_other += o == UpdateOutcome::rejected_gate;
    }
  }
  ASSERT_GT(spikes, 300);
  ASSERT_GE(runs, 4);  // the runs the old filter followed as moves, and then trusted every spike for a while
  EXPECT_EQ(rejected_spikes, spikes);
  EXPECT_GE(f.counters().reacquisitions_refuted, static_cast<std::uint64_t>(pairs));  // each pair's candidate refuted
  EXPECT_EQ(f.counters().reacquisitions_confirmed, 0u);                               // and no run taken for a move
  EXPECT_LE(rejected_other, 8);  // the gate's false alarms: 1e-4 per gate and sample
  // The 5 mm / 3 deg spikes did not reach the state: at a rejected sample the pose is the
  // prediction, as good as the filter is elsewhere (~0.3 mm, ~0.2 deg).
  EXPECT_LT(during.position(), 0.6);
  EXPECT_LT(during.rotation(), 0.4 * kDeg);
  EXPECT_LT(drawable.position(), 0.5);
  EXPECT_LT(worst_drawable_mm, 2.0);  // a 5 mm spike let through would be 5
}

ToolSample static_sample(std::int64_t t, const Eigen::Vector3d& p,
                         const Eigen::Quaterniond& q = Eigen::Quaterniond::Identity()) {
  ToolSample s;
  s.t_sample_ns = s.t_receive_ns = t;
  s.status = ToolStatus::ok;
  s.has_position = s.has_orientation = true;
  s.position_mm = p;
  s.orientation = q;
  return s;
}

TEST(PoseFilter, RealMoveIsFollowedAfterTheConfiguredRejections) {
  PoseFilterConfig c;
  c.reinit_after_rejections = 4;
  PoseFilter f(c);
  std::int64_t t = 0;
  for (int i = 0; i < 100; ++i) ASSERT_NE(f.update(static_sample(t += 25 * kMs, {0, 0, 0})), UpdateOutcome::invalid);
  const Eigen::Vector3d moved(30, 0, 0);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(f.update(static_sample(t += 25 * kMs, moved)), UpdateOutcome::rejected_gate);
    EXPECT_LT(f.state().T_field_sensor.translation_mm.norm(), 0.1);
    EXPECT_TRUE(f.state().flags & kPoseRejected);
  }
  EXPECT_EQ(f.update(static_sample(t += 25 * kMs, moved)), UpdateOutcome::initialised);
  EXPECT_LT((f.state().T_field_sensor.translation_mm - moved).norm(), 1e-9);
  EXPECT_EQ(f.state().flags, kPoseReinitialised | kPoseUnconfirmed);  // a candidate: not drawn yet
  EXPECT_EQ(f.counters().reinit_after_rejections, 1u);
  EXPECT_EQ(f.update(static_sample(t += 25 * kMs, moved)), UpdateOutcome::accepted);
  EXPECT_EQ(f.state().flags, kPoseUnconfirmed);  // one sample away from the old track
  EXPECT_EQ(f.update(static_sample(t += 25 * kMs, moved)), UpdateOutcome::accepted);
  EXPECT_EQ(f.state().flags, 0);  // two: the move is confirmed
  EXPECT_EQ(f.counters().reacquisitions_refuted, 0u);
}

TEST(PoseFilter, AFastMoveIsConfirmedAndFollowed) {
  // At rest, then at once 400 mm/s along x and 2 rad/s about z: far outside the 2 Hz model.
  PoseFilter f;
  std::int64_t t = 0;
  for (int i = 0; i < 100; ++i) (void)f.update(static_sample(t += 25 * kMs, {0, 0, 0}));
  const std::int64_t start = t;
  const auto truth = [&](std::int64_t at) {
    const double s = static_cast<double>(at - start) * 1e-9;
    return Pose{Eigen::Quaterniond(Eigen::AngleAxisd(2.0 * s, Eigen::Vector3d::UnitZ())), {400.0 * s, 0, 0}};
  };
  std::vector<UpdateOutcome> outcomes;
  for (int i = 0; i < 40; ++i) {
    t += 25 * kMs;
    outcomes.push_back(f.update(static_sample(t, truth(t).translation_mm, truth(t).rotation)));
  }
  EXPECT_EQ(outcomes[0], UpdateOutcome::rejected_gate);
  EXPECT_EQ(outcomes[1], UpdateOutcome::initialised);  // the candidate, from the two rejected samples
  EXPECT_EQ(outcomes[2], UpdateOutcome::accepted);     // taken by the candidate; the fourth confirms it
  for (std::size_t i = 3; i < outcomes.size(); ++i) EXPECT_EQ(outcomes[i], UpdateOutcome::accepted) << i;
  EXPECT_EQ(f.counters().reacquisitions_confirmed, 1u);
  EXPECT_EQ(f.counters().reacquisitions_refuted, 0u);
  EXPECT_EQ(f.state().flags, 0);
  EXPECT_LT((f.state().T_field_sensor.translation_mm - truth(t).translation_mm).norm(), 0.5);
  EXPECT_NEAR(f.state().velocity_mm_s.x(), 400.0, 5.0);
  EXPECT_LT(angle_between(f.state().T_field_sensor.rotation, truth(t).rotation), 0.2 * kDeg);
}

// A hand move: minimum jerk from `from` by `distance_mm` along `direction` in `steps` samples.
Eigen::Vector3d minimum_jerk(const Eigen::Vector3d& from, const Eigen::Vector3d& direction, double distance_mm, int i,
                             int steps) {
  const double u = static_cast<double>(i) / steps;
  return from + direction * distance_mm * u * u * u * (10 - 15 * u + 6 * u * u);
}

TEST(PoseFilter, ASpikeAfterAFastHandMoveIsRejectedOnceTheStopHasSettled) {
  // 150 mm in 0.4 s (peak 700 mm/s), then still; a 10 mm spike k samples after the stop. The
  // move opens the filter. Before the second gate the spike was accepted at k = 1 to 13; now
  // only within the stop's own transient (large innovations for a few samples), k <= 7.
  std::vector<int> accepted;
  for (int k = 1; k <= 20; ++k) {
    PoseFilter f;
    std::mt19937 g(1);
    std::normal_distribution<double> noise(0, 0.29);
    const auto measured = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d {
      return p + Eigen::Vector3d(noise(g), noise(g), noise(g));
    };
    std::int64_t t = 0;
    for (int i = 0; i < 100; ++i) (void)f.update(static_sample(t += 25 * kMs, measured({0, 0, 0})));
    for (int i = 1; i <= 16; ++i)
      (void)f.update(static_sample(t += 25 * kMs, measured(minimum_jerk({0, 0, 0}, {1, 0, 0}, 150, i, 16))));
    for (int i = 1; i < k; ++i) (void)f.update(static_sample(t += 25 * kMs, measured({150, 0, 0})));
    EXPECT_EQ(f.counters().reacquisitions_confirmed, 1u) << k;  // the move's onset is a candidate, confirmed
    if (f.update(static_sample(t += 25 * kMs, measured({150, 10, 0}))) != UpdateOutcome::rejected_gate)
      accepted.push_back(k);
  }
  EXPECT_LE(accepted.size(), 5u);
  for (const int k : accepted) EXPECT_LE(k, 7);
}

TEST(PoseFilter, HandMovesWithDistortionSpikesAreFollowedAndTheSpikesNeverDrawn) {
  // 20 runs of 40 moves (10 to 100 mm in 0.5 to 1.5 s, in random directions, pauses of 0.2 to
  // 2 s), 0.5 mm RMS noise and 2 % spikes of 10 mm. Without the second gate one spike in ten
  // was accepted after a move and 1 % of the good samples were hidden.
  int spikes = 0, spikes_accepted = 0, good = 0, good_hidden = 0, drawn = 0, drawn_off = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    PoseFilter f;
    std::mt19937 g(seed);
    std::normal_distribution<double> normal(0, 1);
    std::uniform_real_distribution<double> uniform(0, 1);
    const auto direction = [&] { return Eigen::Vector3d(normal(g), normal(g), normal(g)).normalized(); };
    std::vector<Eigen::Vector3d> path;
    Eigen::Vector3d at = Eigen::Vector3d::Zero();
    for (int move = 0; move < 40; ++move) {
      path.insert(path.end(), static_cast<std::size_t>((0.2 + 1.8 * uniform(g)) / 0.025), at);
      const Eigen::Vector3d d = direction();
      const double distance = 10 + 90 * uniform(g);
      const int steps = static_cast<int>((0.5 + uniform(g)) / 0.025);
      for (int i = 1; i <= steps; ++i) path.push_back(minimum_jerk(at, d, distance, i, steps));
      at = path.back();
    }
    std::int64_t t = 0;
    for (const Eigen::Vector3d& truth : path) {
      const bool spike = uniform(g) < 0.02;
      Eigen::Vector3d measured = truth + 0.29 * Eigen::Vector3d(normal(g), normal(g), normal(g));
      if (spike) measured += 10 * direction();
      const UpdateOutcome o = f.update(static_sample(t += 25 * kMs, measured));
      const bool shown = !(f.state().flags & (kPoseRejected | kPoseUnconfirmed));
      spikes += spike, spikes_accepted += spike && o == UpdateOutcome::accepted;
      good += !spike, good_hidden += !spike && !shown;
      if (shown) ++drawn, drawn_off += (f.state().T_field_sensor.translation_mm - truth).norm() > 3.0;
    }
  }
  ASSERT_GT(spikes, 1000);
  EXPECT_LE(spikes_accepted, spikes / 200) << spikes_accepted << " of " << spikes;  // 2 here
  EXPECT_LE(drawn_off, drawn / 10000) << drawn_off << " of " << drawn << " drawn states 3 mm or more off";
  EXPECT_LT(good_hidden, good / 100) << good_hidden << " of " << good << " good samples hidden";  // 0.85 % here
}

TEST(PoseFilter, SpikesInARowAreRefutedAndLeaveNoTrace) {
  // A still tool, then two distortion spikes 10 mm off in different directions: two rejections
  // in a row, so a candidate; the next good sample refutes it. The state and its covariance
  // are then those of a filter that never saw the spikes.
  PoseFilter f, clean;
  std::int64_t t = 0;
  for (int i = 0; i < 100; ++i) {
    t += 25 * kMs;
    (void)f.update(static_sample(t, {0, 0, 0}));
    (void)clean.update(static_sample(t, {0, 0, 0}));
  }
  EXPECT_EQ(f.update(static_sample(t += 25 * kMs, {10, 0, 0})), UpdateOutcome::rejected_gate);
  EXPECT_EQ(f.update(static_sample(t += 25 * kMs, {0, -10, 0})), UpdateOutcome::initialised);
  EXPECT_EQ(f.state().flags, kPoseReinitialised | kPoseUnconfirmed);
  for (int i = 0; i < 30; ++i) {
    t += 25 * kMs;
    EXPECT_EQ(f.update(static_sample(t, {0, 0, 0})), UpdateOutcome::accepted) << i;
    EXPECT_EQ(f.state().flags, 0) << i;
    (void)clean.update(static_sample(t, {0, 0, 0}));
  }
  EXPECT_EQ(f.counters().reinit_after_rejections, 1u);
  EXPECT_EQ(f.counters().reacquisitions_refuted, 1u);
  EXPECT_EQ(f.counters().reacquisitions_confirmed, 0u);
  EXPECT_LT(f.state().T_field_sensor.translation_mm.norm(), 1e-9);
  const Eigen::Matrix3d pp = clean.position_covariance();
  const Eigen::Matrix<double, 6, 6> pr = clean.rotation_covariance();
  EXPECT_LT((f.position_covariance() - pp).cwiseAbs().maxCoeff(), 1e-9 * pp(0, 0));
  EXPECT_LT((f.rotation_covariance() - pr).cwiseAbs().maxCoeff(), 1e-9 * pr(0, 0));
  // and the gate is as tight as before: a 10 mm spike is still rejected
  EXPECT_EQ(f.update(static_sample(t += 25 * kMs, {0, 0, 10})), UpdateOutcome::rejected_gate);
}

TEST(PoseFilter, ThreeSpikesInARowNeverConfirmAnything) {
  PoseFilter f;
  std::int64_t t = 0;
  for (int i = 0; i < 100; ++i) (void)f.update(static_sample(t += 25 * kMs, {0, 0, 0}));
  const Eigen::Vector3d spikes[] = {{10, 0, 0}, {0, 10, 0}, {-7, 0, 7}};
  for (const auto& p : spikes) {
    (void)f.update(static_sample(t += 25 * kMs, p));
    EXPECT_TRUE(f.state().flags & (kPoseRejected | kPoseUnconfirmed));
  }
  EXPECT_EQ(f.update(static_sample(t += 25 * kMs, {0, 0, 0})), UpdateOutcome::accepted);
  EXPECT_EQ(f.state().flags, 0);
  EXPECT_LT(f.state().T_field_sensor.translation_mm.norm(), 0.05);
}

TEST(PoseFilter, StepResponseIsFastAndDamped) {
  // Gate off: a 2 mm step, as a real small move; responsiveness 6 Hz.
  PoseFilterConfig c;
  c.gate_probability = 1.0;
  PoseFilter f(c);
  std::int64_t t = 0;
  for (int i = 0; i < 200; ++i) (void)f.update(static_sample(t += 25 * kMs, {0, 0, 0}));
  double peak = 0;
  int rise_samples = -1;
  for (int i = 1; i <= 80; ++i) {
    (void)f.update(static_sample(t += 25 * kMs, {2, 0, 0}));
    const double x = f.state().T_field_sensor.translation_mm.x();
    if (rise_samples < 0 && x >= 1.8) rise_samples = i;
    peak = std::max(peak, x);
  }
  EXPECT_GT(rise_samples, 0);
  EXPECT_LE(rise_samples, 5);  // 90 % within 125 ms
  EXPECT_LT(peak, 2.0 * 1.3);  // overshoot under 30 %
  EXPECT_NEAR(f.state().T_field_sensor.translation_mm.x(), 2.0, 1e-3);
}

TEST(PoseFilter, LargerQualityValueWidensTheGate) {
  PoseFilter f;
  std::int64_t t = 0;
  for (int i = 0; i < 100; ++i) (void)f.update(static_sample(t += 25 * kMs, {0, 0, 0}));
  ToolSample off = static_sample(t += 25 * kMs, {2.5, 0, 0});
  PoseFilter g = f;
  EXPECT_EQ(f.update(off), UpdateOutcome::rejected_gate);
  off.quality = 5.0;  // ten times the reference: sigma x10
  EXPECT_EQ(g.update(off), UpdateOutcome::accepted);
  EXPECT_LT(g.state().T_field_sensor.translation_mm.x(), 0.5);  // and weighted little
}

TEST(PoseFilter, PredictsUpToTheHorizonAndRefusesBeyond) {
  // Constant velocity 100 mm/s along x, constant rate 1 rad/s about z: the model is exact.
  PoseFilterConfig c;
  c.horizon_ns = 50 * kMs;
  PoseFilter f(c);
  for (int i = 0; i < 400; ++i) {
    const std::int64_t t = i * 25 * kMs;
    const double ts = static_cast<double>(t) * 1e-9;
    (void)f.update(static_sample(t, {100 * ts, 0, 0}, so3_exp({0, 0, ts})));
  }
  const std::int64_t last = 399 * 25 * kMs;
  const auto p = f.predict(last + 40 * kMs);
  ASSERT_TRUE(p.ok());
  EXPECT_TRUE(p.pose.predicted);
  const double ts = static_cast<double>(last + 40 * kMs) * 1e-9;
  EXPECT_NEAR(p.pose.T_field_sensor.translation_mm.x(), 100 * ts, 0.01);
  EXPECT_LT(angle_between(p.pose.T_field_sensor.rotation, so3_exp({0, 0, ts})), 1e-4);
  EXPECT_GT(p.pose.position_sigma_mm, f.state().position_sigma_mm);  // uncertainty grows
  EXPECT_EQ(f.predict(last + 51 * kMs).reason, NoPose::not_yet);
  EXPECT_EQ(f.predict(last - 1).reason, NoPose::before_oldest);
  EXPECT_EQ(PoseFilter().predict(0).reason, NoPose::not_initialised);
}

TEST(PoseFilter, NoiseRatiosFrom1e_12To1e12StaySoundAndBounded) {
  const sim::SampleStreamConfig sc{.seed = 8, .motion_speed = kLaparoscope};
  for (int e = -12; e <= 12; e += 3) {
    const double ratio = std::pow(10.0, e);
    PoseFilterConfig c;
    c.position_process_noise = ratio * c.position_sigma_mm * c.position_sigma_mm;
    c.rotation_process_noise = ratio * c.rotation_sigma_rad * c.rotation_sigma_rad;
    c.gate_probability = 1.0;  // judge the numerics, not the gate
    const StreamRun r = run_stream(sc, c, 3000);
    SCOPED_TRACE(e);
    EXPECT_TRUE(std::isfinite(r.filtered.position()) && std::isfinite(r.filtered.rotation()));
    if (e >= 3) {  // fast filters track the measurements
      EXPECT_LT(r.filtered.position(), 1.1 * r.raw.position());
    }
    // Stiff ones lag a moving tool but stay within its range of motion.
    EXPECT_LT(r.filtered.position(), 150.0);
    EXPECT_LT(r.filtered.rotation(), std::numbers::pi);
  }
}

TEST(PoseFilter, TimeStepsFromAMicrosecondToTenSeconds) {
  for (std::int64_t dt : {std::int64_t{1'000}, std::int64_t{100'000}, 25 * kMs, 1'000 * kMs, 10'000 * kMs}) {
    PoseFilterConfig c;
    c.reinit_gap_ns = 20'000 * kMs;  // let the 10 s steps propagate rather than restart
    PoseFilter f(c);
    const sim::SampleStream stream({.seed = 9, .motion_speed = kLaparoscope});
    for (int i = 0; i < 500; ++i) {
      auto s = stream.at(static_cast<std::uint64_t>(i));
      s.sample.t_sample_ns = i * dt;
      (void)f.update(s.sample);
      expect_sound(f);
    }
    SCOPED_TRACE(dt);
    EXPECT_EQ(f.counters().invalid, 0u);
    EXPECT_LT(f.state().position_sigma_mm, 10.0);
  }
}

TEST(PoseFilter, BurstsWithOneTimestampDuplicatesAndOutOfOrder) {
  PoseFilter f;
  std::int64_t t = 0;
  for (int i = 0; i < 50; ++i) (void)f.update(static_sample(t += 25 * kMs, {0, 0, 0}));
  // A burst: five different readings stamped alike (USB delivered them together).
  for (int i = 0; i < 5; ++i)
    EXPECT_EQ(f.update(static_sample(t, {0.1 * (i + 1), 0, 0})), UpdateOutcome::accepted) << i;
  expect_sound(f);
  EXPECT_EQ(f.update(static_sample(t, {0.5, 0, 0})), UpdateOutcome::duplicate);
  const FilteredPose before = f.state();
  EXPECT_EQ(f.update(static_sample(t - 1, {9, 9, 9})), UpdateOutcome::out_of_order);
  EXPECT_EQ(f.state().T_field_sensor.translation_mm, before.T_field_sensor.translation_mm);
  EXPECT_EQ(f.counters().duplicate, 1u);
  EXPECT_EQ(f.counters().out_of_order, 1u);
}

TEST(PoseFilter, GapOfSecondsRestartsTheTrack) {
  PoseFilter f;
  std::int64_t t = 0;
  for (int i = 0; i < 50; ++i) (void)f.update(static_sample(t += 25 * kMs, {0, 0, 0}));
  EXPECT_EQ(f.update(static_sample(t += 3'000 * kMs, {40, 0, 0})), UpdateOutcome::initialised);
  EXPECT_EQ(f.counters().reinit_after_gap, 1u);
  EXPECT_EQ(f.state().T_field_sensor.translation_mm.x(), 40.0);
  EXPECT_EQ(f.state().flags, kPoseReinitialised | kPoseUnconfirmed);
  EXPECT_EQ(f.update(static_sample(t += 25 * kMs, {40, 0, 0})), UpdateOutcome::accepted);
  EXPECT_EQ(f.state().flags, 0);
}

TEST(PoseFilter, TheFirstSampleIsNotDrawnUntilTheNextAgrees) {
  PoseFilter f;
  EXPECT_EQ(f.update(static_sample(25 * kMs, {5, 0, 0})), UpdateOutcome::initialised);
  EXPECT_EQ(f.state().flags, kPoseUnconfirmed);
  EXPECT_EQ(f.update(static_sample(50 * kMs, {5, 0, 0})), UpdateOutcome::accepted);
  EXPECT_EQ(f.state().flags, 0);
}

TEST(PoseFilter, NonFiniteAndNonUnitInputNeverEnterTheState) {
  PoseFilter f;
  std::int64_t t = 0;
  for (int i = 0; i < 50; ++i) (void)f.update(static_sample(t += 25 * kMs, {1, 2, 3}));
  const FilteredPose before = f.state();
  ToolSample s = static_sample(t += 25 * kMs, {NAN, 0, 0});
  EXPECT_EQ(f.update(s), UpdateOutcome::invalid);
  s = static_sample(t, {INFINITY, 0, 0});
  EXPECT_EQ(f.update(s), UpdateOutcome::invalid);
  s = static_sample(t, {1, 2, 3}, Eigen::Quaterniond(2, 0, 0, 0));
  EXPECT_EQ(f.update(s), UpdateOutcome::invalid);
  s = static_sample(t, {1, 2, 3}, Eigen::Quaterniond(NAN, 0, 0, 0));
  EXPECT_EQ(f.update(s), UpdateOutcome::invalid);
  s = static_sample(t, {1, 2, 3});
  s.quality = NAN;
  EXPECT_EQ(f.update(s), UpdateOutcome::invalid);
  EXPECT_EQ(f.counters().invalid, 5u);
  EXPECT_EQ(f.state().T_field_sensor.translation_mm, before.T_field_sensor.translation_mm);
  expect_sound(f);
  // No pose in the sample (tool missing) is counted, not an error.
  s.status = ToolStatus::missing;
  EXPECT_EQ(f.update(s), UpdateOutcome::no_pose);
}

TEST(PoseFilter, RotationsThroughHalfTurns) {
  // 2 rad/s about a tilted axis for 10 s: the orientation passes 180 deg many times.
  PoseFilter f;
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 1, 0.3).normalized();
  Rms err;
  for (int i = 0; i < 400; ++i) {
    const double ts = i * 0.025;
    const Eigen::Quaterniond truth = so3_exp(2.0 * ts * axis);
    const Eigen::Quaterniond meas = truth * so3_exp(0.1 * kDeg * Eigen::Vector3d(std::sin(i), std::cos(3 * i), 0.5));
    ASSERT_NE(f.update(static_sample(i * 25 * kMs, {0, 0, 0}, meas)), UpdateOutcome::rejected_gate) << i;
    if (i > 40) err.add(f.state().T_field_sensor, {truth, {0, 0, 0}});
    expect_sound(f);
  }
  EXPECT_LT(err.rotation(), 0.2 * kDeg);
  EXPECT_NEAR(f.state().angular_velocity_rad_s.norm(), 2.0, 0.01);
}

TEST(PoseFilter, FarFromTheOriginBehavesAsNearIt) {
  const StreamRun near = run_stream({.seed = 6, .motion_speed = kLaparoscope}, {}, 2000);
  const StreamRun far =
      run_stream({.seed = 6, .motion_speed = kLaparoscope, .offset_mm = Eigen::Vector3d(1e4, -1e4, 1e4)}, {}, 2000);
  EXPECT_NEAR(far.filtered.position(), near.filtered.position(), 1e-6);
  EXPECT_NEAR(far.filtered.rotation(), near.filtered.rotation(), 1e-9);
}

TEST(PoseFilter, FiveDofSensorHasNoRollAndFiltersItsAxis) {
  PoseFilterConfig c;
  c.five_dof = true;
  const sim::SampleStream stream({.seed = 10, .motion_speed = kLaparoscope, .five_dof = true});
  PoseFilter f(c);
  double raw = 0, filtered = 0;
  int n = 0, rejected = 0;
  for (int i = 0; i < 4000; ++i) {
    const auto s = stream.at(static_cast<std::uint64_t>(i));
    rejected += f.update(s.sample) == UpdateOutcome::rejected_gate;
    const Eigen::Quaterniond q = f.state().T_field_sensor.rotation;
    ASSERT_NEAR(q.z(), 0.0, 1e-9);  // NDI's 5-DOF convention
    if (i < 40) continue;
    const Eigen::Vector3d axis_true = s.truth.rotation * Eigen::Vector3d::UnitZ();
    raw +=
        std::pow(std::acos(std::clamp(axis_true.dot(s.sample.orientation * Eigen::Vector3d::UnitZ()), -1.0, 1.0)), 2);
    filtered += std::pow(std::acos(std::clamp(axis_true.dot(q * Eigen::Vector3d::UnitZ()), -1.0, 1.0)), 2);
    ++n;
  }
  expect_sound(f);
  EXPECT_EQ(f.last_innovation().rotation_dof, 2);
  EXPECT_EQ(rejected, 0);
  EXPECT_LT(std::sqrt(filtered / n), 0.75 * std::sqrt(raw / n));
}

}  // namespace
}  // namespace lapnav::core
