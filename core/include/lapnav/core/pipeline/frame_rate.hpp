#pragma once
// The HUD's frame rate: the screens over the time they took, for the last kWindow periods
// between render starts. A mean of the rate itself would read frames drawn back to back (the
// frames queued at the start, or after a stall) as thousands a second.
#include <array>
#include <cstdint>
#include <limits>

namespace lapnav::core {

class FrameRate {
 public:
  static constexpr std::size_t kWindow = 25;
  void record(std::int64_t period_ns) {
    sum_ns_ += period_ns - periods_[next_];
    periods_[next_] = period_ns;
    next_ = (next_ + 1) % kWindow;
    if (count_ < kWindow) ++count_;
  }
  // NaN before a period with any time in it.
  double per_second() const {
    return sum_ns_ > 0 ? static_cast<double>(count_) * 1e9 / static_cast<double>(sum_ns_)
                       : std::numeric_limits<double>::quiet_NaN();
  }

 private:
  std::array<std::int64_t, kWindow> periods_{};
  std::size_t next_ = 0, count_ = 0;
  std::int64_t sum_ns_ = 0;
};

}  // namespace lapnav::core
