// The real-time pipeline's pieces without threads of their own: the log histogram against
// exact order statistics, the latest-value slot's and the queue's hand-off (run under TSan by
// scripts/test), and the overlay gate's decision for each hazard of the safety rules of docs/architecture.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <random>
#include <stdexcept>
#include <thread>
#include <vector>

#include "lapnav/core/pipeline/controls.hpp"
#include "lapnav/core/pipeline/frame_rate.hpp"
#include "lapnav/core/pipeline/latest_slot.hpp"
#include "lapnav/core/pipeline/log_histogram.hpp"
#include "lapnav/core/pipeline/noise_warning.hpp"
#include "lapnav/core/pipeline/overlay_gate.hpp"
#include "lapnav/core/pipeline/spsc_queue.hpp"

namespace lapnav::core {
namespace {

constexpr std::int64_t kMs = 1'000'000;

TEST(LatencyHistogram, QuantilesWithinSixTenthsOfAPercentOfTheExactOrderStatistics) {
  std::mt19937 rng(3);
  std::lognormal_distribution<double> d(std::log(4e6), 1.5);  // around 4 ms, 1 us .. seconds
  std::vector<std::int64_t> v(20000);
  LatencyHistogram h;
  for (auto& x : v) h.record(x = std::max<std::int64_t>(1001, static_cast<std::int64_t>(d(rng))));
  std::sort(v.begin(), v.end());
  for (double p : {0.01, 0.5, 0.9, 0.95, 0.99, 0.999}) {
    const auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
    const double exact_ms = static_cast<double>(v[rank - 1]) / 1e6;
    EXPECT_NEAR(h.quantile(p), exact_ms, 0.006 * exact_ms) << p;
  }
  EXPECT_DOUBLE_EQ(h.max(), static_cast<double>(v.back()) / 1e6);
  EXPECT_DOUBLE_EQ(h.min(), static_cast<double>(v.front()) / 1e6);
  EXPECT_DOUBLE_EQ(h.quantile(1.0), h.max());
  EXPECT_EQ(h.count(), v.size());
}

TEST(LatencyHistogram, EmptyIsNaNAndExtremesAreClampedNotLost) {
  LatencyHistogram h;
  EXPECT_TRUE(std::isnan(h.quantile(0.5)));
  EXPECT_TRUE(std::isnan(h.mean()));
  h.record(-5);               // a clock step: counted as 0
  h.record(400'000'000'000);  // 400 s: the overflow bin
  EXPECT_EQ(h.count(), 2u);
  EXPECT_DOUBLE_EQ(h.min(), 0);
  EXPECT_DOUBLE_EQ(h.quantile(1.0), 400'000);
  EXPECT_DOUBLE_EQ(h.quantile(0.5), 0);
  LatencyHistogram other;
  other.record(2 * kMs);
  h.merge(other);
  EXPECT_EQ(h.count(), 3u);
  EXPECT_NEAR(h.quantile(0.5), 2, 0.06);
  LogHistogram errors(1e-4);
  EXPECT_DEATH(h.merge(errors), "log histograms with other bins merged");  // a programming error
}

TEST(LogHistogram, OverlayErrorsInPixelsWithinSixTenthsOfAPercentAndNoValueFromNaN) {
  std::mt19937 rng(5);
  std::gamma_distribution<double> d(2.0, 0.2);  // around 0.4 px, a tail to a few px
  std::vector<double> v(50000);
  LogHistogram h(1e-4);
  for (auto& x : v) h.record(x = d(rng));
  h.record(std::nan(""));  // a target out of view: no value
  h.record(INFINITY);
  std::sort(v.begin(), v.end());
  ASSERT_EQ(h.count(), v.size());
  for (double p : {0.5, 0.95, 0.99}) {
    const double exact = v[static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1];
    EXPECT_NEAR(h.quantile(p), exact, 0.006 * exact) << p;
  }
  double sum = 0;
  for (double x : v) sum += x;
  EXPECT_NEAR(h.mean(), sum / static_cast<double>(v.size()), 1e-12);
  EXPECT_DOUBLE_EQ(h.max(), v.back());
}

TEST(FrameRate, IsTheScreensOverTheirTimeSoABacklogDrawnAtOnceDoesNotReadAsMillions) {
  FrameRate rate;
  EXPECT_TRUE(std::isnan(rate.per_second()));
  for (int i = 0; i < 4; ++i) rate.record(0);  // the frames queued at the start, drawn back to back
  EXPECT_TRUE(std::isnan(rate.per_second()));
  rate.record(40'000'000);
  EXPECT_DOUBLE_EQ(rate.per_second(), 5 / 0.04);  // five screens in 40 ms
  for (int i = 0; i < 20; ++i) rate.record(40'000'000);
  EXPECT_DOUBLE_EQ(rate.per_second(), 25 / 0.84);  // the window still holds the four
  for (int i = 0; i < 4; ++i) rate.record(40'000'000);
  EXPECT_DOUBLE_EQ(rate.per_second(), 25.0);              // and now holds 25 video periods
  for (int i = 0; i < 25; ++i) rate.record(100'000'000);  // a 10 fps stretch replaces them all
  EXPECT_DOUBLE_EQ(rate.per_second(), 10.0);
}

TEST(LatestSlot, TheConsumerGetsTheNewestValueAndDropsAreCounted) {
  LatestSlot<int> slot(0);
  EXPECT_FALSE(slot.fresh());
  EXPECT_EQ(slot.take(), nullptr);
  slot.back() = 1;
  slot.publish();
  EXPECT_TRUE(slot.fresh());
  slot.back() = 2;
  slot.publish();  // 1 never seen
  const int* v = slot.take();
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(*v, 2);
  EXPECT_FALSE(slot.fresh());
  EXPECT_EQ(slot.take(), nullptr);
  EXPECT_EQ(slot.overwritten(), 1u);
}

// A producer writes whole arrays of one value; the consumer must never see a torn one, values
// arrive in order, and every value is either seen or counted as overwritten.
TEST(LatestSlot, HandsOverWholeValuesBetweenThreads) {
  constexpr int kValues = 200000;
  LatestSlot<std::vector<int>> slot(std::vector<int>(64, -1));
  std::thread producer([&] {
    for (int i = 0; i < kValues; ++i) {
      auto& b = slot.back();
      std::fill(b.begin(), b.end(), i);
      slot.publish();
    }
  });
  int last = -1, seen = 0;
  bool torn = false, backwards = false;
  while (last < kValues - 1) {
    const auto* v = slot.take();
    if (!v) continue;
    const int x = v->front();
    torn |= std::any_of(v->begin(), v->end(), [&](int y) { return y != x; });
    backwards |= x <= last;
    last = x;
    ++seen;
  }
  producer.join();
  EXPECT_FALSE(torn);
  EXPECT_FALSE(backwards);
  EXPECT_EQ(static_cast<std::uint64_t>(seen) + slot.overwritten(), static_cast<std::uint64_t>(kValues));
}

OverlayGateInput good_input() {
  OverlayGateInput in;
  in.calibrated = true;
  in.link_up = true;
  in.t_frame_ns = 1000 * kMs;
  in.pose.pose.has_position = in.pose.pose.has_orientation = true;
  in.newest_measurement_ns = 990 * kMs;
  in.newest_rms_mm = 0.1;
  return in;
}

TEST(SpscQueue, RefusesWhenFullAndGivesBackInOrder) {
  SpscQueue<int> q(3);
  int v = 0;
  EXPECT_FALSE(q.pop(v));
  for (int i = 1; i <= 3; ++i) EXPECT_TRUE(q.push(i));
  EXPECT_FALSE(q.push(4));  // full: refused, nothing overwritten
  for (int i = 1; i <= 3; ++i) {
    ASSERT_TRUE(q.pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(q.pop(v));
  EXPECT_TRUE(q.push(5));  // and round again
  ASSERT_TRUE(q.pop(v));
  EXPECT_EQ(v, 5);
}

// Every value pushed is either taken, in order and whole, or was refused at the push.
TEST(SpscQueue, HandsOverEveryValueInOrderBetweenThreads) {
  constexpr int kValues = 200000;
  SpscQueue<std::array<int, 16>> q(64);
  std::atomic<bool> done{false};
  int refused = 0;  // the producer's, read after the join
  std::thread producer([&] {
    for (int i = 0; i < kValues; ++i) {
      std::array<int, 16> a;
      a.fill(i);
      refused += !q.push(a);
    }
    done = true;
  });
  std::vector<int> taken;
  bool torn = false;
  const auto drain = [&] {
    std::array<int, 16> a{};
    while (q.pop(a)) {
      torn |= std::any_of(a.begin(), a.end(), [&](int x) { return x != a[0]; });
      taken.push_back(a[0]);
    }
  };
  while (!done) drain();
  producer.join();
  drain();
  EXPECT_FALSE(torn);
  EXPECT_TRUE(std::is_sorted(taken.begin(), taken.end()) &&
              std::adjacent_find(taken.begin(), taken.end()) == taken.end());
  EXPECT_EQ(taken.size() + static_cast<std::size_t>(refused), std::size_t{kValues});
}

TEST(OverlayGate, ShowsAGoodPoseWithItsAge) {
  const auto d = decide_overlay(good_input(), {});
  EXPECT_TRUE(d.shown());
  EXPECT_DOUBLE_EQ(d.pose_age_ms, 10);
  auto in = good_input();
  in.newest_measurement_ns = 1010 * kMs;  // interpolated: the frame is older than the newest data
  EXPECT_DOUBLE_EQ(decide_overlay(in, {}).pose_age_ms, 0);
}

TEST(OverlayGate, HidesForEachHazardWithItsReason) {
  struct Case {
    void (*breaks)(OverlayGateInput&);
    HideReason reason;
  };
  const Case cases[] = {
      {[](OverlayGateInput& in) { in.calibrated = false; }, HideReason::no_calibration},
      {[](OverlayGateInput& in) { in.link_up = false; }, HideReason::tracker_link_down},
      {[](OverlayGateInput& in) { in.pose.reason = NoPose::not_initialised; }, HideReason::no_tracker_data},
      {[](OverlayGateInput& in) { in.pose.reason = NoPose::tool_missing; }, HideReason::tool_missing},
      {[](OverlayGateInput& in) {
         in.pose.reason = NoPose::tool_missing;
         in.pose.pose.flags = kPoseOutOfVolume;
       },
       HideReason::out_of_volume},
      {[](OverlayGateInput& in) { in.pose.reason = NoPose::before_oldest; }, HideReason::frame_too_old},
      {[](OverlayGateInput& in) { in.pose.reason = NoPose::not_yet; }, HideReason::pose_stale},
      {[](OverlayGateInput& in) { in.newest_measurement_ns = in.t_frame_ns - 101 * kMs; }, HideReason::pose_stale},
      {[](OverlayGateInput& in) { in.newest_measurement_ns.reset(); }, HideReason::pose_stale},
      {[](OverlayGateInput& in) { in.pose.pose.flags = kPoseRejected; }, HideReason::gate_rejected},
      {[](OverlayGateInput& in) { in.pose.pose.flags = kPoseUnconfirmed | kPoseReinitialised; },
       HideReason::pose_unconfirmed},
      {[](OverlayGateInput& in) { in.pose.pose.flags = kPosePartial; }, HideReason::partially_out},
      {[](OverlayGateInput& in) { in.newest_rms_mm = 1.5; }, HideReason::high_rms},
      {[](OverlayGateInput& in) { in.newest_rms_mm = std::nan(""); }, HideReason::high_rms},
  };
  for (const auto& c : cases) {
    auto in = good_input();
    c.breaks(in);
    const auto d = decide_overlay(in, {});
    EXPECT_FALSE(d.shown()) << describe(c.reason);
    EXPECT_EQ(d.reason, c.reason) << describe(d.reason) << " instead of " << describe(c.reason);
    EXPECT_FALSE(describe(d.reason).empty());
  }
}

TEST(OverlayGate, TheAgeLimitIsTheScenes) {
  auto in = good_input();
  in.newest_measurement_ns = in.t_frame_ns - 100 * kMs;  // exactly at the limit: still shown
  EXPECT_TRUE(decide_overlay(in, {}).shown());
  EXPECT_EQ(decide_overlay(in, {.max_pose_age_ns = 50 * kMs}).reason, HideReason::pose_stale);
}

}  // namespace
}  // namespace lapnav::core

namespace lapnav::core {
namespace {

TEST(ControlMapper, FiresOncePerDebouncedPressOfItsInputs) {
  const ControlBinding bindings[] = {{0x01, ControlAction::toggle_overlay}, {0x06, ControlAction::cycle_layers}};
  ControlMapper m(bindings, 20 * kMs);
  std::array<ControlAction, 8> fired{};
  EXPECT_EQ(m.update(0x01, 0, fired), 0u);        // pressed, not yet stable
  EXPECT_EQ(m.update(0x00, 5 * kMs, fired), 0u);  // a bounce
  EXPECT_EQ(m.update(0x01, 8 * kMs, fired), 0u);
  EXPECT_EQ(m.update(0x01, 27 * kMs, fired), 0u);  // 19 ms stable
  ASSERT_EQ(m.update(0x01, 28 * kMs, fired), 1u);  // 20 ms: fires
  EXPECT_EQ(fired[0], ControlAction::toggle_overlay);
  EXPECT_EQ(m.update(0x01, 500 * kMs, fired), 0u);  // held: no repeat
  EXPECT_EQ(m.update(0x00, 600 * kMs, fired), 0u);
  EXPECT_EQ(m.update(0x00, 700 * kMs, fired), 0u);  // released: nothing fires
  ASSERT_EQ(m.update(0x05, 800 * kMs, fired), 0u);
  ASSERT_EQ(m.update(0x05, 820 * kMs, fired), 2u);  // both bindings at once, in order
  EXPECT_EQ(fired[0], ControlAction::toggle_overlay);
  EXPECT_EQ(fired[1], ControlAction::cycle_layers);
  EXPECT_EQ(m.update(0x04, 900 * kMs, fired), 0u);
  EXPECT_EQ(m.update(0x04, 930 * kMs, fired), 0u);  // 0x04 was already down: a release of 0x01 fires nothing
  EXPECT_EQ(m.stable_inputs(), 0x04u);
}

TEST(StatusLight, FaultsWarningsAndOk) {
  EXPECT_EQ(status_light(HideReason::none), StatusLight::ok);
  EXPECT_EQ(status_light(HideReason::switched_off), StatusLight::ok);
  for (auto r :
       {HideReason::tool_missing, HideReason::out_of_volume, HideReason::pose_stale, HideReason::gate_rejected,
        HideReason::pose_unconfirmed, HideReason::partially_out, HideReason::high_rms, HideReason::frame_too_old})
    EXPECT_EQ(status_light(r), StatusLight::warning) << name(r);
  for (auto r :
       {HideReason::no_calibration, HideReason::tracker_link_down, HideReason::no_tracker_data, HideReason::no_video})
    EXPECT_EQ(status_light(r), StatusLight::fault) << name(r);
}

TEST(NoiseWarning, ComesOnAtTwiceTheSpecificationAndGoesOffBelowOnePointSeven) {
  NoiseWarning w("camera sensor");
  std::string text = "left over";
  const auto at = [](double position, double rotation) {
    FilterNoise n;
    n.position_ratio = position, n.rotation_ratio = rotation;
    return n;
  };
  EXPECT_FALSE(w.update(at(1.9, 1.0), text));
  EXPECT_EQ(text, "");
  EXPECT_TRUE(w.update(at(1.0, 2.0), text));  // rotation alone
  EXPECT_EQ(text, "camera sensor noise 2.0x its specification: metal near the field, or the field's edge?");
  EXPECT_TRUE(w.update(at(1.8, 1.0), text));  // between the lines: stays on
  EXPECT_EQ(text, "camera sensor noise 1.8x its specification: metal near the field, or the field's edge?");
  EXPECT_FALSE(w.update(at(1.69, 1.0), text));
  EXPECT_EQ(text, "");
  EXPECT_FALSE(w.update(at(1.9, 1.9), text));  // between the lines: stays off
  EXPECT_FALSE(w.on());
}

}  // namespace
}  // namespace lapnav::core
