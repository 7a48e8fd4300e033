#pragma once
// The latencies or periods of one pipeline stage (DESIGN.md "The real-time loop": per-stage
// latency histograms, loop period jitter). Recording never allocates, so the real-time threads
// may call it: fixed log-spaced bins from 1 us to 100 s, 40 per decade, so each bin is 5.9 %
// wide. A quantile is the geometric centre of the bin holding the nearest-rank sample, clamped
// to the exact minimum and maximum, so it is within 3 % of the sample's value; the first and last
// ranks are the exact minimum and maximum. Count, mean,
// minimum and maximum are exact. Single-threaded: each stage owns its histograms.
#include <array>
#include <cstdint>

namespace lapnav::core {

class LatencyHistogram {
 public:
  void record(std::int64_t ns);  // below 1 us counts in the first bin; negative values as 0
  std::uint64_t count() const { return count_; }
  // p in [0, 1]; NaN when nothing was recorded.
  double quantile_ms(double p) const;
  double mean_ms() const;
  double min_ms() const;
  double max_ms() const;
  void merge(const LatencyHistogram& other);

 private:
  static constexpr int kPerDecade = 40;
  static constexpr int kDecades = 8;  // 1e3 .. 1e11 ns
  static constexpr int kBins = kPerDecade * kDecades + 1;  // the last: 100 s and over
  static int bin_of(std::int64_t ns);
  std::array<std::uint64_t, kBins> bins_{};
  std::uint64_t count_ = 0;
  double sum_ns_ = 0;
  std::int64_t min_ns_ = 0, max_ns_ = 0;
};

}  // namespace lapnav::core
