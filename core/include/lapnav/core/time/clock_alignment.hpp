#pragma once
// Device time to host CLOCK_MONOTONIC (docs/architecture.md "Frames, units, time"; timestamp
// filtering as PlusLib does it). A device stamps each measurement with a tick count (Aurora frame
// numbers at ~40 Hz; any counter at a known nominal rate); the host stamps its arrival. The
// arrival is the measurement time plus a delay that is never negative and often large (USB
// serial: FTDI latency timer, scheduling, bursts), so
//   t_receive_i = a + b * ticks_i + d_min + e_i,   e_i >= 0.
// Least squares would be pulled up by the delays. Instead the fit is the line below every
// point of the window that lies closest to them on average (Moon, Skelly, Towsley 1999):
// minimise sum(t_receive_i - line(ticks_i)) subject to line <= every point. Its solution is the
// edge of the lower convex hull that spans the mean tick, found in O(window) by a monotone
// chain over the (already sorted) window. It follows drift, ignores late deliveries however
// large, and is exact once a few deliveries arrive with the minimum delay.
//   t_sample = line(ticks) - fixed_latency + tracker_offset
// fixed_latency (the minimum delivery delay, e.g. one reply's transmission time) and
// tracker_offset (the tracker-to-video offset the temporal calibration measures) are
// parameters; the line itself cannot tell a constant delay from an offset.
//
// Never silently dropped: a sample whose arrival is later than the model by more than
// max_delay, or earlier than it (a clock step), is flagged clock_suspect and counted, and still
// mapped. A tick count that goes backwards (device reset, TSTART) restarts the model, counted.
#include <cstdint>
#include <vector>

namespace lapnav::core {

struct ClockAlignmentConfig {
  double nominal_tick_hz = 40.0;                // Aurora frame counter
  std::size_t window = 400;                     // pairs in the fit (10 s at 40 Hz)
  std::int64_t max_delay_ns = 50'000'000;       // later than the model by more: suspect
  std::int64_t early_tolerance_ns = 2'000'000;  // earlier than the fitted model by more: suspect
  double max_rate_error = 0.01;                 // fitted rate further from nominal: use nominal
  std::int64_t fixed_latency_ns = 0;
  std::int64_t tracker_offset_ns = 0;
};

struct ClockMapping {
  std::int64_t t_sample_ns = 0;
  bool suspect = false;
};

struct ClockAlignmentCounters {
  std::uint64_t samples = 0, suspect_late = 0, suspect_early = 0, restarts = 0, rate_rejected = 0;
};

class ClockAlignment {
 public:
  explicit ClockAlignment(const ClockAlignmentConfig& config = {});

  // One measurement: its device tick count (unwrapped, increasing) and host arrival time.
  ClockMapping add(std::int64_t device_ticks, std::int64_t t_receive_ns);
  // The current model at any tick count (no parameters applied: the earliest-arrival line).
  std::int64_t arrival_line_ns(std::int64_t device_ticks) const;

  double rate_hz() const { return 1e9 / ns_per_tick_; }
  double drift_ppm() const { return (rate_hz() / config_.nominal_tick_hz - 1.0) * 1e6; }  // + = device fast
  const ClockAlignmentCounters& counters() const { return counters_; }
  const ClockAlignmentConfig& config() const { return config_; }
  void reset();

 private:
  struct Point {
    std::int64_t ticks, t_ns;
  };
  void refit();
  const Point& point(std::size_t k) const { return ring_[(start_ + k) % ring_.size()]; }

  ClockAlignmentConfig config_;
  ClockAlignmentCounters counters_;
  std::vector<Point> ring_;
  std::vector<std::size_t> hull_;  // scratch for the monotone chain, preallocated
  std::size_t start_ = 0, count_ = 0;
  bool fitted_ = false;  // the line's rate comes from the data, not the nominal
  // The line: t = origin_ns_ + (ticks - origin_ticks_) * ns_per_tick_
  std::int64_t origin_ticks_ = 0, origin_ns_ = 0;
  double ns_per_tick_;
};

// 32-bit device counters (the Aurora frame number) to a 64-bit count that keeps increasing
// across a wrap. A step back by more than half the range is a wrap; a smaller one is a
// reset, passed through as a decrease for ClockAlignment to see.
class TickUnwrapper {
 public:
  std::int64_t unwrap(std::uint32_t ticks);

 private:
  bool started_ = false;
  std::uint32_t last_ = 0;
  std::int64_t value_ = 0;
};

}  // namespace lapnav::core
