#pragma once
// The spread of a positive quantity over a run of any length (docs/architecture.md "The real-time loop":
// per-stage latency histograms, loop period jitter; and the overlay error of every frame).
// Recording never allocates, so the real-time threads may call it: fixed log-spaced bins over 8
// decades from `lowest`, 200 per decade, so each bin is 1.16 % wide (12.8 kB a histogram). A
// quantile is the geometric centre of the bin holding the nearest-rank sample, clamped to the
// exact minimum and maximum, so it is within 0.58 % of the sample's value (0.26 ms at a 45 ms
// goal); the first and last ranks are the exact minimum and maximum. Count, mean, minimum and maximum are exact.
// Single-threaded: each owner records its own.
#include <array>
#include <cstdint>

namespace lapnav::core {

class LogHistogram {
 public:
  explicit LogHistogram(double lowest) : lowest_(lowest) {}
  // Below `lowest` counts in the first bin, from 1e8 lowest in the last; a negative value as 0.
  // NaN and infinities are no values: not recorded (the caller counts what they mean).
  void record(double v);
  std::uint64_t count() const { return count_; }
  // p in [0, 1]; NaN when nothing was recorded, as are the mean, minimum and maximum.
  double quantile(double p) const;
  double mean() const;
  double min() const;
  double max() const;
  void merge(const LogHistogram& other);  // one with the same `lowest`

 private:
  static constexpr int kPerDecade = 200;
  static constexpr int kDecades = 8;
  static constexpr int kBins = kPerDecade * kDecades + 1;  // the last: 1e8 lowest and over
  int bin_of(double v) const;
  double lowest_;
  std::array<std::uint64_t, kBins> bins_{};
  std::uint64_t count_ = 0;
  double sum_ = 0, min_ = 0, max_ = 0;
};

// Latencies and periods: recorded in ns, reported in ms, binned from 1 us to 100 s.
class LatencyHistogram : public LogHistogram {
 public:
  LatencyHistogram() : LogHistogram(1e-3) {}
  void record(std::int64_t ns) { LogHistogram::record(static_cast<double>(ns) / 1e6); }
};

}  // namespace lapnav::core
