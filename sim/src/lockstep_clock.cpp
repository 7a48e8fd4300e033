#include "lapnav/sim/lockstep_clock.hpp"

#include <algorithm>

#include "lapnav/core/check.hpp"

namespace lapnav::sim {
namespace {

thread_local const LockstepClock* t_entered = nullptr;  // the clock this thread entered, if any

}  // namespace

void LockstepClock::wake(Sleeper& s) const {
  s.woken = true;
  if (s.entered) --entered_sleeping_;
  s.wake.notify_one();
}

void LockstepClock::move_to(std::int64_t t_ns) const {
  if (t_ns > now_.load()) now_.store(t_ns, std::memory_order_release);
  const std::int64_t now = now_.load();
  std::erase_if(sleepers_, [&](Sleeper* s) {
    if (s->until_ns > now) return false;
    wake(*s);
    return true;
  });
}

void LockstepClock::step_if_all_sleep() const {
  // A thread that did not enter does not hold the clock once woken: steps go on until an
  // entered thread wakes.
  while (entered_ > 0 && entered_sleeping_ == entered_ && !sleepers_.empty()) {
    const auto earliest = std::min_element(sleepers_.begin(), sleepers_.end(), [](const Sleeper* a, const Sleeper* b) {
      return a->until_ns < b->until_ns;
    });
    move_to((*earliest)->until_ns);
  }
}

void LockstepClock::sleep_until_ns(std::int64_t t_ns) const {
  std::unique_lock lock(mutex_);
  sleep(lock, t_ns, false);
}

void LockstepClock::wait_event_until(std::int64_t deadline_ns, std::uint64_t seen) const {
  std::unique_lock lock(mutex_);
  if (events_.load() == seen) sleep(lock, deadline_ns, true);
}

void LockstepClock::notify_event() const {
  std::lock_guard lock(mutex_);
  events_.fetch_add(1, std::memory_order_acq_rel);
  std::erase_if(sleepers_, [&](Sleeper* s) {
    if (!s->for_event) return false;
    wake(*s);
    return true;
  });
}

void LockstepClock::sleep(std::unique_lock<std::mutex>& lock, std::int64_t t_ns, bool for_event) const {
  if (t_ns <= now_.load()) return;
  if (entered_ == 0) {
    move_to(t_ns);
    return;
  }
  Sleeper me{t_ns, t_entered == this, for_event};
  sleepers_.push_back(&me);
  if (me.entered) ++entered_sleeping_;
  step_if_all_sleep();
  // A thread that did not enter is woken by the entered ones' steps, or moves the clock itself
  // once the last of them has left.
  me.wake.wait(lock, [&] { return me.woken || entered_ == 0; });
  if (!me.woken) {
    std::erase(sleepers_, &me);
    move_to(t_ns);
  }
}

void LockstepClock::advance_ns(std::int64_t d_ns) const {
  std::lock_guard lock(mutex_);
  move_to(now_.load() + d_ns);
}

bool LockstepClock::stepped() const {
  std::lock_guard lock(mutex_);
  return entered_ > 0;
}

void LockstepClock::enter() const {
  LAPNAV_CHECK(t_entered == nullptr, "a thread enters one clock, once");
  t_entered = this;
  std::lock_guard lock(mutex_);
  ++entered_;
}

void LockstepClock::leave() const {
  LAPNAV_CHECK(t_entered == this, "a thread leaves the clock it entered");
  t_entered = nullptr;
  std::lock_guard lock(mutex_);
  --entered_;
  if (entered_ == 0) {
    for (Sleeper* s : sleepers_) s->wake.notify_one();
  } else {
    step_if_all_sleep();
  }
}

}  // namespace lapnav::sim
