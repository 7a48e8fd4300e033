#include "lapnav/core/pipeline/latency_histogram.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lapnav::core {

int LatencyHistogram::bin_of(std::int64_t ns) {
  if (ns <= 1000) return 0;
  const int b = static_cast<int>(std::floor(std::log10(static_cast<double>(ns) / 1000.0) * kPerDecade));
  return std::clamp(b, 0, kBins - 1);
}

void LatencyHistogram::record(std::int64_t ns) {
  ns = std::max<std::int64_t>(ns, 0);
  ++bins_[static_cast<std::size_t>(bin_of(ns))];
  min_ns_ = count_ == 0 ? ns : std::min(min_ns_, ns);
  max_ns_ = count_ == 0 ? ns : std::max(max_ns_, ns);
  ++count_;
  sum_ns_ += static_cast<double>(ns);
}

double LatencyHistogram::quantile_ms(double p) const {
  if (count_ == 0) return std::numeric_limits<double>::quiet_NaN();
  // Nearest rank: the smallest sample with at least p of all samples at or below it.
  const auto rank = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::ceil(std::clamp(p, 0.0, 1.0) * static_cast<double>(count_))));
  if (rank == count_) return max_ms();
  if (rank == 1) return min_ms();
  std::uint64_t seen = 0;
  int b = 0;
  for (; b < kBins; ++b) {
    seen += bins_[static_cast<std::size_t>(b)];
    if (seen >= rank) break;
  }
  const double centre_ns = 1000.0 * std::pow(10.0, (b + 0.5) / kPerDecade);
  return std::clamp(centre_ns, static_cast<double>(min_ns_), static_cast<double>(max_ns_)) / 1e6;
}

double LatencyHistogram::mean_ms() const {
  return count_ == 0 ? std::numeric_limits<double>::quiet_NaN() : sum_ns_ / static_cast<double>(count_) / 1e6;
}
double LatencyHistogram::min_ms() const {
  return count_ == 0 ? std::numeric_limits<double>::quiet_NaN() : static_cast<double>(min_ns_) / 1e6;
}
double LatencyHistogram::max_ms() const {
  return count_ == 0 ? std::numeric_limits<double>::quiet_NaN() : static_cast<double>(max_ns_) / 1e6;
}

void LatencyHistogram::merge(const LatencyHistogram& o) {
  if (o.count_ == 0) return;
  for (std::size_t i = 0; i < bins_.size(); ++i) bins_[i] += o.bins_[i];
  min_ns_ = count_ == 0 ? o.min_ns_ : std::min(min_ns_, o.min_ns_);
  max_ns_ = count_ == 0 ? o.max_ns_ : std::max(max_ns_, o.max_ns_);
  count_ += o.count_;
  sum_ns_ += o.sum_ns_;
}

}  // namespace lapnav::core
