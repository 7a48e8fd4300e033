#pragma once
// Time source for everything above hal (docs/architecture.md "Frames, units, time"): int64 nanoseconds
// of CLOCK_MONOTONIC. Injected, so simulated runs can substitute their own.
#include <cstdint>
#include <latch>
#include <memory>
#include <thread>

namespace lapnav::hal {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual std::int64_t now_ns() const = 0;
  virtual void sleep_until_ns(std::int64_t t_ns) const = 0;
  void sleep_for_ns(std::int64_t d_ns) const { sleep_until_ns(now_ns() + d_ns); }

  // A stepped clock's time passes only while every thread that entered it waits on it
  // (sim::LockstepClock). A wait for what another of its threads does (bytes written to a port,
  // a frame published) then sleeps on the clock, to be woken by that thread's notify_event(),
  // instead of blocking where the clock cannot see it (wait_until below).
  virtual bool stepped() const { return false; }
  // The calling thread takes part in the clock's steps until it leaves (ClockThread below).
  virtual void enter() const {}
  virtual void leave() const {}
  // Events notified so far; a wait for one sleeps until the deadline or the next notify_event()
  // (at once if one came after `seen`).
  virtual std::uint64_t events() const { return 0; }
  virtual void wait_event_until(std::int64_t deadline_ns, std::uint64_t /*seen*/) const { sleep_until_ns(deadline_ns); }
  virtual void notify_event() const {}
};

constexpr std::int64_t kNsPerMs = 1'000'000;
constexpr std::int64_t kNsPerS = 1'000'000'000;

// CLOCK_MONOTONIC; sleeps with clock_nanosleep(TIMER_ABSTIME), so no drift accumulates.
class MonotonicClock final : public Clock {
 public:
  std::int64_t now_ns() const override;
  void sleep_until_ns(std::int64_t t_ns) const override;
};

// The process-wide monotonic clock, for code that is not handed one.
const Clock& monotonic_clock();

// The calling thread takes part in `clock`'s steps for this object's life. A thread that blocks
// on anything but the clock (a join) leaves first, or the clock would wait for it.
class ClockThread {
 public:
  explicit ClockThread(const Clock& clock) : clock_(clock) { clock_.enter(); }
  ~ClockThread() { clock_.leave(); }
  ClockThread(const ClockThread&) = delete;
  ClockThread& operator=(const ClockThread&) = delete;

 private:
  const Clock& clock_;
};

// Starts body() on a thread that takes part in `clock`'s steps from before this returns: the
// clock does not move on without it in between.
template <class Body>
std::thread thread_on_clock(const Clock& clock, Body body) {
  // Shared: the new thread may still be inside count_down() when wait() returns here.
  auto entered = std::make_shared<std::latch>(1);
  std::thread thread([&clock, entered, body = std::move(body)]() mutable {
    const ClockThread on_clock(clock);
    entered->count_down();
    body();
  });
  entered->wait();
  return thread;
}

// Waits until ready() holds or `clock` reaches deadline_ns; returns ready()'s last answer. On a
// stepped clock it looks again at each event notified (whoever makes ready() true notifies one);
// otherwise block(timeout_ns) waits in the kernel (poll, a semaphore) and says whether it is ready.
template <class Ready, class Block>
bool wait_until(const Clock& clock, std::int64_t deadline_ns, Ready ready, Block block) {
  if (!clock.stepped()) {
    const std::int64_t left = deadline_ns - clock.now_ns();
    return block(left > 0 ? left : 0);
  }
  for (;;) {
    const std::uint64_t seen = clock.events();
    if (ready()) return true;
    if (clock.now_ns() >= deadline_ns) return false;
    clock.wait_event_until(deadline_ns, seen);
  }
}

}  // namespace lapnav::hal
