// The measurement noise the pose filter learns online (measurement_noise.hpp), against the
// simulator's truth: the Aurora-like stream (40 Hz, smooth hand-held motion) with its jitter
// at 1, 2 and 4 times the configured value and the quality value nominal throughout.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "filter_streams.hpp"
#include "lapnav/core/filter/measurement_noise.hpp"
#include "lapnav/core/filter/pose_filter.hpp"
#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/sim/sample_stream.hpp"

namespace lapnav::core {
namespace {

constexpr double kDeg = std::numbers::pi / 180;
using testing_streams::kLaparoscope;
constexpr int kSamples = 4000;  // 100 s at 40 Hz
constexpr int kSettle = 400;    // the first 10 s

// The stream's jitter per axis at `factor` times the configured noise (0.5 mm and 0.3 deg RMS
// in 3D, the defaults' 0.29 mm and 0.17 deg per axis).
double position_sigma(double factor) { return factor * 0.5 / std::sqrt(3.0); }
double rotation_sigma(double factor) { return factor * 0.3 * kDeg / std::sqrt(3.0); }

sim::SampleStreamConfig noisy(double factor, std::uint64_t seed, double speed = kLaparoscope) {
  return {.seed = seed, .motion_speed = speed, .position_rms_mm = 0.5 * factor, .rotation_rms_deg = 0.3 * factor};
}

PoseFilterConfig by_hand(double factor) {
  PoseFilterConfig c;
  c.learn_noise = false;
  c.position_sigma_mm = position_sigma(factor);
  c.rotation_sigma_rad = rotation_sigma(factor);
  return c;
}

double position_over_raw(const testing_streams::StreamRun& r) { return r.filtered.position() / r.raw.position(); }
double rotation_over_raw(const testing_streams::StreamRun& r) { return r.filtered.rotation() / r.raw.rotation(); }

testing_streams::StreamRun run(const sim::SampleStreamConfig& sc, const PoseFilterConfig& fc) {
  return testing_streams::run_stream(sc, fc, kSamples, kSettle);
}

TEST(LearnedNoise, SmoothsAtEveryNoiseLevelAsTheFilterSetByHandToTheTruth) {
  // Two seeds of hand-held motion, and a still tool.
  for (double factor : {1.0, 2.0, 4.0}) {
    for (auto [seed, speed] : {std::pair{5u, kLaparoscope}, std::pair{6u, kLaparoscope}, std::pair{5u, 0.0}}) {
      SCOPED_TRACE(testing::Message() << "noise x" << factor << " seed " << seed << " speed " << speed);
      const auto learned = run(noisy(factor, seed, speed), {});
      const auto hand = run(noisy(factor, seed, speed), by_hand(factor));
      EXPECT_LE(position_over_raw(learned), 0.75);
      EXPECT_LE(rotation_over_raw(learned), 0.75);
      EXPECT_LE(learned.filtered.position(), 1.1 * hand.filtered.position());
      EXPECT_LE(learned.filtered.rotation(), 1.1 * hand.filtered.rotation());
      // Without learning, the filter takes the excess noise for motion and stops smoothing.
      if (factor >= 2) {
        PoseFilterConfig fixed;
        fixed.learn_noise = false;
        EXPECT_GT(position_over_raw(run(noisy(factor, seed, speed), fixed)), 0.85);
      }
    }
  }
}

TEST(LearnedNoise, IsWithinFifteenPercentOfTheTruthAfterTenSeconds) {
  for (double factor : {1.0, 2.0, 4.0}) {
    for (double speed : {0.0, kLaparoscope}) {
      SCOPED_TRACE(testing::Message() << "noise x" << factor << " speed " << speed);
      const sim::SampleStream stream(noisy(factor, 7, speed));
      PoseFilter f;
      EXPECT_FALSE(f.noise().learned.position_sigma_mm);
      for (int i = 0; i < kSamples; ++i) {
        (void)f.update(stream.at(static_cast<std::uint64_t>(i)).sample);
        if (i < kSettle || i % 40) continue;  // each second from 10 s on
        ASSERT_TRUE(f.noise().learned.position_sigma_mm && f.noise().learned.rotation_sigma_rad);
        EXPECT_NEAR(*f.noise().learned.position_sigma_mm, position_sigma(factor), 0.15 * position_sigma(factor)) << i;
        EXPECT_NEAR(*f.noise().learned.rotation_sigma_rad, rotation_sigma(factor), 0.15 * rotation_sigma(factor)) << i;
      }
      // The ratio the filter uses: the learned noise over the configured, never below 1.
      EXPECT_NEAR(f.noise().position_ratio,
                  std::max(1.0, *f.noise().learned.position_sigma_mm / f.config().position_sigma_mm), 1e-12);
    }
  }
}

TEST(LearnedNoise, IsUnbiasedOverALongRun) {
  // 30 minutes still and moving: the window's estimates average to the truth (the cut of
  // outlying blocks corrected for), where a bias of 2 % would be five times the mean's spread.
  for (double speed : {0.0, kLaparoscope}) {
    SCOPED_TRACE(testing::Message() << "speed " << speed);
    const sim::SampleStream stream(noisy(1.0, 14, speed));
    MeasurementNoise noise({.window_samples = 160});
    double p2 = 0, r2 = 0;
    int n = 0;
    for (int i = 0; i < 72'000; ++i) {
      noise.add(stream.at(static_cast<std::uint64_t>(i)).sample);
      if (i % 160 != 159 || i < 160) continue;  // one estimate per window, each window new
      p2 += std::pow(*noise.learned().position_sigma_mm, 2);
      r2 += std::pow(*noise.learned().rotation_sigma_rad, 2);
      ++n;
    }
    EXPECT_NEAR(p2 / n / std::pow(position_sigma(1), 2), 1.0, 0.02);
    EXPECT_NEAR(r2 / n / std::pow(rotation_sigma(1), 2), 1.0, 0.02);
  }
}

// The first time from `from` on at which the learned position and rotation noise are both
// within 15 % of the truth and stay there to the end; -1: never.
double seconds_to_follow(const sim::SampleStreamConfig& sc, double after_factor, int from) {
  const sim::SampleStream stream(sc);
  PoseFilter f;
  int settled = -1;
  for (int i = 0; i < kSamples; ++i) {
    (void)f.update(stream.at(static_cast<std::uint64_t>(i)).sample);
    if (i < from) continue;
    const double p = f.noise().learned.position_sigma_mm.value_or(NAN) / position_sigma(after_factor);
    const double r = f.noise().learned.rotation_sigma_rad.value_or(NAN) / rotation_sigma(after_factor);
    const bool within = std::abs(p - 1) <= 0.15 && std::abs(r - 1) <= 0.15;
    if (!within) settled = -1;
    if (within && settled < 0) settled = i;
  }
  return settled < 0 ? -1 : (settled - from) / sc.rate_hz;
}

TEST(LearnedNoise, FollowsAStepInTheNoiseWithinFiveSeconds) {
  const int half = kSamples / 2;
  for (auto [before, after] : {std::pair{1.0, 3.0}, std::pair{3.0, 1.0}, std::pair{1.0, 4.0}}) {
    SCOPED_TRACE(testing::Message() << "noise x" << before << " then x" << after);
    sim::SampleStreamConfig sc = noisy(before, 8);
    sc.noisier_from_ns = sim::SampleStream(sc).t_ns(half);
    sc.noise_factor = after / before;
    const double s = seconds_to_follow(sc, after, half);
    EXPECT_GE(s, 0);
    EXPECT_LE(s, 5.0);
  }
}

TEST(LearnedNoise, SpikesAndFastMovesAreNotTakenForNoise) {
  // 2 % and 10 % of the samples 5 mm and 3 deg off (metal passing: at 10 %, 57 % of the blocks
  // hold one), and the emulators' motion, 2.5 times the laparoscope's speed.
  for (auto [jumps, speed] :
       {std::pair{0.02, kLaparoscope}, std::pair{0.1, kLaparoscope}, std::pair{0.0, 1.0}, std::pair{0.02, 1.0}}) {
    SCOPED_TRACE(testing::Message() << "spikes " << jumps << " speed " << speed);
    sim::SampleStreamConfig sc = noisy(1.0, 9, speed);
    sc.jump_probability = jumps;
    const sim::SampleStream stream(sc);
    PoseFilter f;
    for (int i = 0; i < kSamples; ++i) (void)f.update(stream.at(static_cast<std::uint64_t>(i)).sample);
    EXPECT_NEAR(*f.noise().learned.position_sigma_mm, position_sigma(1), 0.15 * position_sigma(1));
    EXPECT_NEAR(*f.noise().learned.rotation_sigma_rad, rotation_sigma(1), 0.15 * rotation_sigma(1));
  }
}

TEST(LearnedNoise, NeverBelowTheConfiguredNoiseNorAboveItsCeiling) {
  // A tracker quieter than its specification: learned as it is, used as configured.
  const sim::SampleStream quiet(noisy(0.25, 10));
  PoseFilter f;
  for (int i = 0; i < 800; ++i) (void)f.update(quiet.at(static_cast<std::uint64_t>(i)).sample);
  EXPECT_NEAR(*f.noise().learned.position_sigma_mm, position_sigma(0.25), 0.15 * position_sigma(0.25));
  EXPECT_EQ(f.noise().position_ratio, 1.0);
  EXPECT_EQ(f.noise().rotation_ratio, 1.0);
  // Far noisier than any field: the ratio stops at noise_max_ratio.
  const sim::SampleStream wild(noisy(40, 10));
  PoseFilter g;
  for (int i = 0; i < 800; ++i) (void)g.update(wild.at(static_cast<std::uint64_t>(i)).sample);
  EXPECT_GT(*g.noise().learned.position_sigma_mm, 20 * position_sigma(1));
  EXPECT_EQ(g.noise().position_ratio, g.config().noise_max_ratio);
  EXPECT_EQ(g.noise().rotation_ratio, g.config().noise_max_ratio);
  // Off, nothing is learned.
  PoseFilter off({.learn_noise = false});
  for (int i = 0; i < 800; ++i) (void)off.update(wild.at(static_cast<std::uint64_t>(i)).sample);
  EXPECT_FALSE(off.noise().learned.position_sigma_mm);
  EXPECT_EQ(off.noise().position_ratio, 1.0);
}

TEST(LearnedNoise, SamplesAtUnevenTimesAreFittedAtTheirOwnTimes) {
  // The emulators' motion, each sample measured up to 40 % of a period early or late (a host
  // stamping with a coarse tick): the fit uses the times, so the motion leaves nothing.
  const sim::SampleStream stream(noisy(1.0, 11, 1.0));
  MeasurementNoise uneven({.window_samples = 160});
  for (int i = 0; i < 800; ++i) {
    const auto even = stream.at(static_cast<std::uint64_t>(i));
    ToolSample s = even.sample;
    s.t_sample_ns += static_cast<std::int64_t>((i % 5 - 2) * 0.2 * 25'000'000);
    const Pose truth = stream.truth_at(s.t_sample_ns);
    s.position_mm = truth.translation_mm + (even.sample.position_mm - even.truth.translation_mm);
    s.orientation = truth.rotation * (even.truth.rotation.conjugate() * even.sample.orientation);
    uneven.add(s);
  }
  EXPECT_NEAR(*uneven.learned().position_sigma_mm, position_sigma(1), 0.15 * position_sigma(1));
  EXPECT_NEAR(*uneven.learned().rotation_sigma_rad, rotation_sigma(1), 0.15 * rotation_sigma(1));
}

TEST(LearnedNoise, GapsStartABlockAfresh) {
  // Seven samples, then a second's gap, over and over: no block of eight ever fills.
  MeasurementNoise gaps({.window_samples = 40});
  const sim::SampleStream stream(noisy(1.0, 11, 0.0));
  for (int i = 0; i < 700; ++i) {
    ToolSample s = stream.at(static_cast<std::uint64_t>(i)).sample;
    s.t_sample_ns += (i / 7) * 1'000'000'000LL;
    gaps.add(s);
  }
  EXPECT_FALSE(gaps.learned().position_sigma_mm);
  EXPECT_FALSE(gaps.learned().rotation_sigma_rad);
}

TEST(LearnedNoise, FiveDofCountsTheCoilAxisOnly) {
  sim::SampleStreamConfig sc = noisy(2.0, 12);
  sc.five_dof = true;
  const sim::SampleStream stream(sc);
  PoseFilter f({.five_dof = true});
  for (int i = 0; i < kSamples; ++i) (void)f.update(stream.at(static_cast<std::uint64_t>(i)).sample);
  EXPECT_NEAR(*f.noise().learned.rotation_sigma_rad, rotation_sigma(2), 0.15 * rotation_sigma(2));
  EXPECT_NEAR(*f.noise().learned.position_sigma_mm, position_sigma(2), 0.15 * position_sigma(2));
}

TEST(LearnedNoise, StiffAndExtremeInputsGiveFiniteNoise) {
  // Exact repeats of one pose (noise 0), a kilometre from the origin, and steps of a microsecond.
  for (auto [offset_mm, rate_hz, rms] :
       {std::tuple{0.0, 40.0, 0.0}, std::tuple{9e5, 40.0, 0.5}, std::tuple{0.0, 1e6, 0.5}, std::tuple{0.0, 0.2, 0.5}}) {
    SCOPED_TRACE(testing::Message() << offset_mm << " mm " << rate_hz << " Hz " << rms << " mm");
    sim::SampleStreamConfig sc = noisy(1.0, 13, 0.0);
    sc.offset_mm = Eigen::Vector3d::Constant(offset_mm);
    sc.rate_hz = rate_hz;
    sc.position_rms_mm = rms;
    const sim::SampleStream stream(sc);
    PoseFilter f({.nominal_rate_hz = rate_hz, .reinit_gap_ns = 10'000'000'000, .noise_window_s = 100 / rate_hz});
    for (int i = 0; i < 400; ++i) (void)f.update(stream.at(static_cast<std::uint64_t>(i)).sample);
    ASSERT_TRUE(f.noise().learned.position_sigma_mm);
    EXPECT_TRUE(std::isfinite(*f.noise().learned.position_sigma_mm));
    EXPECT_TRUE(std::isfinite(*f.noise().learned.rotation_sigma_rad));
    EXPECT_TRUE(f.state().T_field_sensor.is_finite());
    EXPECT_GE(f.noise().position_ratio, 1.0);
    EXPECT_LE(f.noise().position_ratio, f.config().noise_max_ratio);
  }
}

}  // namespace
}  // namespace lapnav::core
