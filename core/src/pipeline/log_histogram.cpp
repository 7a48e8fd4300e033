#include "lapnav/core/pipeline/log_histogram.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lapnav/core/check.hpp"

namespace lapnav::core {

int LogHistogram::bin_of(double v) const {
  if (v <= lowest_) return 0;
  const int b = static_cast<int>(std::floor(std::log10(v / lowest_) * kPerDecade));
  return std::clamp(b, 0, kBins - 1);
}

void LogHistogram::record(double v) {
  if (!std::isfinite(v)) return;
  v = std::max(v, 0.0);
  ++bins_[static_cast<std::size_t>(bin_of(v))];
  min_ = count_ == 0 ? v : std::min(min_, v);
  max_ = count_ == 0 ? v : std::max(max_, v);
  ++count_;
  sum_ += v;
}

double LogHistogram::quantile(double p) const {
  if (count_ == 0) return std::numeric_limits<double>::quiet_NaN();
  // Nearest rank: the smallest sample with at least p of all samples at or below it.
  const auto rank = std::max<std::uint64_t>(
      1, static_cast<std::uint64_t>(std::ceil(std::clamp(p, 0.0, 1.0) * static_cast<double>(count_))));
  if (rank == count_) return max_;
  if (rank == 1) return min_;
  std::uint64_t seen = 0;
  int b = 0;
  for (; b < kBins; ++b) {
    seen += bins_[static_cast<std::size_t>(b)];
    if (seen >= rank) break;
  }
  return std::clamp(lowest_ * std::pow(10.0, (b + 0.5) / kPerDecade), min_, max_);
}

double LogHistogram::mean() const {
  return count_ == 0 ? std::numeric_limits<double>::quiet_NaN() : sum_ / static_cast<double>(count_);
}
double LogHistogram::min() const { return count_ == 0 ? std::numeric_limits<double>::quiet_NaN() : min_; }
double LogHistogram::max() const { return count_ == 0 ? std::numeric_limits<double>::quiet_NaN() : max_; }

void LogHistogram::merge(const LogHistogram& o) {
  LAPNAV_CHECK(o.lowest_ == lowest_, "log histograms with other bins merged");
  if (o.count_ == 0) return;
  for (std::size_t i = 0; i < bins_.size(); ++i) bins_[i] += o.bins_[i];
  min_ = count_ == 0 ? o.min_ : std::min(min_, o.min_);
  max_ = count_ == 0 ? o.max_ : std::max(max_, o.max_);
  count_ += o.count_;
  sum_ += o.sum_;
}

}  // namespace lapnav::core
