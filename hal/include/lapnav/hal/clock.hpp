#pragma once
// Time source for everything above hal (docs/architecture.md "Frames, units, time"): int64 nanoseconds
// of CLOCK_MONOTONIC. Injected, so simulated runs can substitute their own.
#include <cstdint>

namespace lapnav::hal {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual std::int64_t now_ns() const = 0;
  virtual void sleep_until_ns(std::int64_t t_ns) const = 0;
  void sleep_for_ns(std::int64_t d_ns) const { sleep_until_ns(now_ns() + d_ns); }
};

// CLOCK_MONOTONIC; sleeps with clock_nanosleep(TIMER_ABSTIME), so no drift accumulates.
class MonotonicClock final : public Clock {
 public:
  std::int64_t now_ns() const override;
  void sleep_until_ns(std::int64_t t_ns) const override;
};

// The process-wide monotonic clock, for code that is not handed one.
const Clock& monotonic_clock();

constexpr std::int64_t kNsPerMs = 1'000'000;
constexpr std::int64_t kNsPerS = 1'000'000'000;

}  // namespace lapnav::hal
