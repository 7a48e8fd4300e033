#pragma once
// A clock that only moves when someone sleeps on it (PX4's lockstep idea, docs/architecture.md
// "Conventions to follow"): simulated devices then run deterministically and faster than real time.
//   No thread entered: a sleep moves the clock to its end at once.
//   Threads entered (hal::ClockThread): the clock is stepped (hal::Clock::stepped). It stands
//   still while any entered thread works, and once all of them sleep on it, it moves to the
//   earliest end among the sleepers and wakes those whose sleep is over. A thread waiting for an
//   event (bytes on a port) is woken, at the same time, by the thread that notifies it. A
//   program's run then takes the same clock time however slow the machine (a sanitizer build)
//   draws and decodes.
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <vector>

#include "lapnav/hal/clock.hpp"

namespace lapnav::sim {

class LockstepClock final : public hal::Clock {
 public:
  explicit LockstepClock(std::int64_t start_ns = 1'000'000'000) : now_(start_ns) {}
  std::int64_t now_ns() const override { return now_.load(std::memory_order_acquire); }
  void sleep_until_ns(std::int64_t t_ns) const override;
  // Moves the clock on by d_ns, waking the sleepers whose time it passes.
  void advance_ns(std::int64_t d_ns) const;
  bool stepped() const override;
  void enter() const override;
  void leave() const override;
  std::uint64_t events() const override { return events_.load(std::memory_order_acquire); }
  void wait_event_until(std::int64_t deadline_ns, std::uint64_t seen) const override;
  void notify_event() const override;

 private:
  struct Sleeper {
    std::int64_t until_ns;
    bool entered;    // an entered thread, which the clock waits for
    bool for_event;  // woken by notify_event() too
    bool woken = false;
    std::condition_variable wake;
  };
  void sleep(std::unique_lock<std::mutex>& lock, std::int64_t t_ns, bool for_event) const;
  void wake(Sleeper& s) const;            // with the lock held
  void move_to(std::int64_t t_ns) const;  // with the lock held
  void step_if_all_sleep() const;         // with the lock held
  mutable std::mutex mutex_;
  mutable std::vector<Sleeper*> sleepers_;
  mutable int entered_ = 0, entered_sleeping_ = 0;
  mutable std::atomic<std::int64_t> now_;
  mutable std::atomic<std::uint64_t> events_{0};
};

}  // namespace lapnav::sim
