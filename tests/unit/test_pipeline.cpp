// The real-time pipeline's pieces without threads of their own: the latency histogram against
// exact order statistics, the latest-value slot's hand-off (run under TSan by scripts/test), and
// the overlay gate's decision for each hazard of DESIGN.md's safety rules.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <thread>
#include <vector>

#include "lapnav/core/pipeline/latency_histogram.hpp"
#include "lapnav/core/pipeline/latest_slot.hpp"
#include "lapnav/core/pipeline/overlay_gate.hpp"

namespace lapnav::core {
namespace {

constexpr std::int64_t kMs = 1'000'000;

TEST(LatencyHistogram, QuantilesWithinThreePercentOfTheExactOrderStatistics) {
  std::mt19937 rng(3);
  std::lognormal_distribution<double> d(std::log(4e6), 1.5);  // around 4 ms, 1 us .. seconds
  std::vector<std::int64_t> v(20000);
  LatencyHistogram h;
  for (auto& x : v) h.record(x = std::max<std::int64_t>(1001, static_cast<std::int64_t>(d(rng))));
  std::sort(v.begin(), v.end());
  for (double p : {0.01, 0.5, 0.9, 0.95, 0.99, 0.999}) {
    const auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
    const double exact_ms = static_cast<double>(v[rank - 1]) / 1e6;
    EXPECT_NEAR(h.quantile_ms(p), exact_ms, 0.03 * exact_ms) << p;
  }
  EXPECT_DOUBLE_EQ(h.max_ms(), static_cast<double>(v.back()) / 1e6);
  EXPECT_DOUBLE_EQ(h.min_ms(), static_cast<double>(v.front()) / 1e6);
  EXPECT_DOUBLE_EQ(h.quantile_ms(1.0), h.max_ms());
  EXPECT_EQ(h.count(), v.size());
}

TEST(LatencyHistogram, EmptyIsNaNAndExtremesAreClampedNotLost) {
  LatencyHistogram h;
  EXPECT_TRUE(std::isnan(h.quantile_ms(0.5)));
  EXPECT_TRUE(std::isnan(h.mean_ms()));
  h.record(-5);            // a clock step: counted as 0
  h.record(400'000'000'000);  // 400 s: the overflow bin
  EXPECT_EQ(h.count(), 2u);
  EXPECT_DOUBLE_EQ(h.min_ms(), 0);
  EXPECT_DOUBLE_EQ(h.quantile_ms(1.0), 400'000);
  EXPECT_DOUBLE_EQ(h.quantile_ms(0.5), 0);
  LatencyHistogram other;
  other.record(2 * kMs);
  h.merge(other);
  EXPECT_EQ(h.count(), 3u);
  EXPECT_NEAR(h.quantile_ms(0.5), 2, 0.06);
}

TEST(LatestSlot, TheConsumerGetsTheNewestValueAndDropsAreCounted) {
  LatestSlot<int> slot(0);
  EXPECT_EQ(slot.take(), nullptr);
  slot.back() = 1;
  slot.publish();
  slot.back() = 2;
  slot.publish();  // 1 never seen
  const int* v = slot.take();
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(*v, 2);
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
  in.newest_status = ToolStatus::ok;
  in.newest_rms_mm = 0.1;
  return in;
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
         in.newest_status = ToolStatus::out_of_volume;
       },
       HideReason::out_of_volume},
      {[](OverlayGateInput& in) { in.pose.reason = NoPose::before_oldest; }, HideReason::frame_too_old},
      {[](OverlayGateInput& in) { in.pose.reason = NoPose::not_yet; }, HideReason::pose_stale},
      {[](OverlayGateInput& in) { in.newest_measurement_ns = in.t_frame_ns - 101 * kMs; }, HideReason::pose_stale},
      {[](OverlayGateInput& in) { in.newest_measurement_ns.reset(); }, HideReason::pose_stale},
      {[](OverlayGateInput& in) { in.pose.pose.flags = kPoseRejected; }, HideReason::gate_rejected},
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
