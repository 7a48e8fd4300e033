// ClockAlignment against a simulated device clock (drift, offset, one-sided USB-serial delays,
// bursts, stalls, resets), and TickUnwrapper across the 32-bit wrap.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "lapnav/core/time/clock_alignment.hpp"
#include "lapnav/sim/trajectory.hpp"

namespace lapnav::core {
namespace {

constexpr std::int64_t kMs = 1'000'000;

// A 40 Hz device clock running 80 ppm fast. Delivery: 1.5 ms minimum, plus an exponential tail
// (mean 3 ms), plus an FTDI 16 ms latency-timer wait on one reply in ten.
struct SimulatedLink {
  double drift = 80e-6;
  std::int64_t offset_ns = 123'456'789;
  std::int64_t min_delay_ns = 1'500'000;
  std::int64_t measured_ns(std::int64_t frame) const {
    return offset_ns + std::llround(static_cast<double>(frame) * 25e6 / (1 + drift));
  }
  std::int64_t delay_ns(std::int64_t frame) const {
    const auto f = static_cast<std::uint64_t>(frame);
    double d = static_cast<double>(min_delay_ns) - 3e6 * std::log(sim::uniform01(42, 1, f, 0));
    if (sim::uniform01(42, 2, f, 0) < 0.1) d += 16e6;
    return std::llround(d);
  }
};

TEST(ClockAlignment, RecoversMeasurementTimesThroughOneSidedDelay) {
  const SimulatedLink link;
  ClockAlignmentConfig c;
  c.fixed_latency_ns = link.min_delay_ns;
  ClockAlignment clock(c);
  double worst = 0, raw_sq = 0, mapped_sq = 0;
  int n = 0;
  for (std::int64_t f = 0; f < 4000; ++f) {
    const std::int64_t truth = link.measured_ns(f);
    const ClockMapping m = clock.add(f, truth + link.delay_ns(f));
    EXPECT_FALSE(m.suspect) << f;
    if (f < 200) continue;  // a 5 s warm-up: from then on the rate is fitted
    const double e = static_cast<double>(m.t_sample_ns - truth);
    worst = std::max(worst, std::abs(e));
    mapped_sq += e * e;
    raw_sq += std::pow(static_cast<double>(link.delay_ns(f) - link.min_delay_ns), 2);
    ++n;
  }
  EXPECT_LT(worst, 0.3e6);  // 0.3 ms, against raw delays of up to ~40 ms
  EXPECT_LT(std::sqrt(mapped_sq / n), 0.05 * std::sqrt(raw_sq / n));
  EXPECT_NEAR(clock.drift_ppm(), 80.0, 10.0);
  EXPECT_EQ(clock.counters().suspect_late + clock.counters().suspect_early, 0u);
}

TEST(ClockAlignment, StallsAreFlaggedCountedAndStillMapped) {
  const SimulatedLink link;
  ClockAlignment clock;
  int flagged = 0;
  for (std::int64_t f = 0; f < 800; ++f) {
    std::int64_t arrival = link.measured_ns(f) + link.delay_ns(f);
    // A 300 ms stall at frame 500: frames 500..511 arrive together, late, in order.
    if (f >= 500 && f < 512) arrival = link.measured_ns(511) + 1'000'000 + (f - 500) * 10'000;
    const ClockMapping m = clock.add(f, arrival);
    flagged += m.suspect;
    EXPECT_LE(m.t_sample_ns, arrival);
    if (f >= 500 && f < 512) {
      // Mapped to when the device measured them, not when they came.
      EXPECT_NEAR(static_cast<double>(m.t_sample_ns - link.measured_ns(f)), 1.5e6, 1.0e6) << f;
    }
  }
  EXPECT_GE(flagged, 9);  // the ones more than 50 ms late
  EXPECT_LE(flagged, 12);
  EXPECT_EQ(clock.counters().suspect_late, static_cast<std::uint64_t>(flagged));
  EXPECT_EQ(clock.counters().samples, 800u);
}

TEST(ClockAlignment, DeviceResetRestartsTheModel) {
  ClockAlignment clock;
  for (std::int64_t f = 0; f < 200; ++f) (void)clock.add(f + 1000, f * 25 * kMs + 2 * kMs);
  // TSTART reset the frame counter to 0 two seconds later.
  const std::int64_t t0 = 200 * 25 * kMs + 2000 * kMs;
  for (std::int64_t f = 0; f < 200; ++f) {
    const ClockMapping m = clock.add(f, t0 + f * 25 * kMs + 2 * kMs);
    EXPECT_NEAR(static_cast<double>(m.t_sample_ns), static_cast<double>(t0 + f * 25 * kMs + 2 * kMs), 0.1e6);
  }
  EXPECT_EQ(clock.counters().restarts, 1u);
}

TEST(ClockAlignment, ImplausibleRateFallsBackToNominal) {
  // The config says 40 Hz; the device counts at 60 Hz (a Polaris): refused, counted, nominal used.
  ClockAlignment clock;
  for (std::int64_t f = 0; f < 400; ++f) (void)clock.add(f, f * 1'000'000'000 / 60);
  EXPECT_GT(clock.counters().rate_rejected, 0u);
  EXPECT_NEAR(clock.rate_hz(), 40.0, 1e-9);
}

TEST(TickUnwrapper, CarriesThroughTheWrapAndShowsResets) {
  TickUnwrapper u;
  EXPECT_EQ(u.unwrap(0xFFFFFFFEu), 0xFFFFFFFEll);
  EXPECT_EQ(u.unwrap(0xFFFFFFFFu), 0xFFFFFFFFll);
  EXPECT_EQ(u.unwrap(0u), 0x100000000ll);
  EXPECT_EQ(u.unwrap(3u), 0x100000003ll);
  EXPECT_LT(u.unwrap(1u), 0x100000003ll);  // a reset goes backwards, for ClockAlignment to see
}

}  // namespace
}  // namespace lapnav::core
