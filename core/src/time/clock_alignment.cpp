#include "lapnav/core/time/clock_alignment.hpp"

#include <algorithm>
#include <cmath>

namespace lapnav::core {
namespace {
constexpr double kMinSpanForRateS = 2.0;  // shorter windows take the nominal rate
}

ClockAlignment::ClockAlignment(const ClockAlignmentConfig& config)
    : config_(config), ring_(std::max<std::size_t>(config.window, 2)), ns_per_tick_(1e9 / config.nominal_tick_hz) {
  hull_.reserve(ring_.size());
}

void ClockAlignment::reset() {
  start_ = count_ = 0;
  fitted_ = false;
  ns_per_tick_ = 1e9 / config_.nominal_tick_hz;
}

std::int64_t ClockAlignment::arrival_line_ns(std::int64_t ticks) const {
  return origin_ns_ + std::llround(static_cast<double>(ticks - origin_ticks_) * ns_per_tick_);
}

void ClockAlignment::refit() {
  // Coordinates relative to the oldest point keep every value exact in a double.
  const Point& p0 = point(0);
  auto x = [&](std::size_t k) { return static_cast<double>(point(k).ticks - p0.ticks); };
  auto y = [&](std::size_t k) { return static_cast<double>(point(k).t_ns - p0.t_ns); };
  const double nominal = 1e9 / config_.nominal_tick_hz;
  const double span_s = x(count_ - 1) * nominal * 1e-9;
  if (count_ >= 3 && span_s >= kMinSpanForRateS) {
    hull_.clear();
    double mean_x = 0;
    for (std::size_t k = 0; k < count_; ++k) {
      mean_x += x(k);
      while (hull_.size() >= 2) {  // lower hull: keep only left turns
        const std::size_t a = hull_[hull_.size() - 2], b = hull_.back();
        const double cross = (x(b) - x(a)) * (y(k) - y(a)) - (y(b) - y(a)) * (x(k) - x(a));
        if (cross > 0) break;
        hull_.pop_back();
      }
      hull_.push_back(k);
    }
    mean_x /= static_cast<double>(count_);
    std::size_t i = 0;
    while (i + 2 < hull_.size() && x(hull_[i + 1]) < mean_x) ++i;
    const std::size_t a = hull_[i], b = hull_[i + 1];
    const double slope = (y(b) - y(a)) / (x(b) - x(a));
    if (std::abs(slope / nominal - 1.0) <= config_.max_rate_error) {
      ns_per_tick_ = slope;
      fitted_ = true;
      origin_ticks_ = point(a).ticks;
      origin_ns_ = point(a).t_ns;
      return;
    }
    ++counters_.rate_rejected;
  }
  // Nominal rate, through the point that arrived soonest relative to it.
  ns_per_tick_ = nominal;
  fitted_ = false;
  std::size_t best = 0;
  for (std::size_t k = 1; k < count_; ++k)
    if (y(k) - x(k) * nominal < y(best) - x(best) * nominal) best = k;
  origin_ticks_ = point(best).ticks;
  origin_ns_ = point(best).t_ns;
}

ClockMapping ClockAlignment::add(std::int64_t ticks, std::int64_t t_receive_ns) {
  ++counters_.samples;
  ClockMapping out;
  if (count_ > 0 && ticks < point(count_ - 1).ticks) {
    ++counters_.restarts;
    reset();
  }
  if (count_ > 0) {
    const std::int64_t residual = t_receive_ns - arrival_line_ns(ticks);
    if (residual > config_.max_delay_ns) {
      ++counters_.suspect_late;
      out.suspect = true;
    } else if (fitted_ && residual < -config_.early_tolerance_ns) {  // warm-up lines sit high
      ++counters_.suspect_early;
      out.suspect = true;
    }
  }
  if (count_ > 0 && ticks == point(count_ - 1).ticks) {
    // The same device frame again (another reply of it): keep its earliest arrival.
    Point& last = ring_[(start_ + count_ - 1) % ring_.size()];
    last.t_ns = std::min(last.t_ns, t_receive_ns);
  } else if (count_ < ring_.size()) {
    ring_[(start_ + count_++) % ring_.size()] = {ticks, t_receive_ns};
  } else {
    ring_[start_] = {ticks, t_receive_ns};
    start_ = (start_ + 1) % ring_.size();
  }
  refit();
  out.t_sample_ns =
      std::min(arrival_line_ns(ticks), t_receive_ns) - config_.fixed_latency_ns + config_.tracker_offset_ns;
  return out;
}

std::int64_t TickUnwrapper::unwrap(std::uint32_t ticks) {
  if (!started_) {
    started_ = true;
    last_ = ticks;
    value_ = ticks;
    return value_;
  }
  // Modular difference: a wrap past 2^32 is a small step forward.
  value_ += static_cast<std::int32_t>(ticks - last_);
  last_ = ticks;
  return value_;
}

}  // namespace lapnav::core
