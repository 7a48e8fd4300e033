#pragma once
// A clock that only moves when someone sleeps on it (PX4's lockstep idea, docs/architecture.md "Conventions
// to follow"): simulated devices then run deterministically and faster than real time.
#include <algorithm>
#include <atomic>

#include "lapnav/hal/clock.hpp"

namespace lapnav::sim {

class LockstepClock final : public hal::Clock {
 public:
  explicit LockstepClock(std::int64_t start_ns = 1'000'000'000) : now_(start_ns) {}
  std::int64_t now_ns() const override { return now_.load(); }
  void sleep_until_ns(std::int64_t t_ns) const override {
    std::int64_t cur = now_.load();
    while (t_ns > cur && !now_.compare_exchange_weak(cur, t_ns)) {
    }
  }
  void advance_ns(std::int64_t d_ns) const { now_ += d_ns; }

 private:
  mutable std::atomic<std::int64_t> now_;
};

}  // namespace lapnav::sim
