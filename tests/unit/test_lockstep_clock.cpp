// The lockstep clock (sim/lockstep_clock.hpp) with threads entered: it stands while any of them
// works, moves to the earliest end among the sleepers once all sleep, wakes a thread that did not
// enter with its steps, and lets go when the last entered thread leaves. And the waits for what
// another thread does (hal::wait_until, a port's read on a pty): woken by that thread's event at
// the clock time it happened, or at the deadline of the clock's time, never the wall's.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <thread>

#include "lapnav/hal/clock.hpp"
#include "lapnav/hal/poll_readable.hpp"
#include "lapnav/hal/posix_serial_port.hpp"
#include "lapnav/hal/pty.hpp"
#include "lapnav/sim/lockstep_clock.hpp"

namespace lapnav::sim {
namespace {

constexpr std::int64_t kT0 = 1'000'000'000, kMs = hal::kNsPerMs;

TEST(LockstepClock, WithNoThreadEnteredASleepMovesItToTheSleepsEnd) {
  LockstepClock clock(kT0);
  EXPECT_FALSE(clock.stepped());
  clock.sleep_for_ns(5 * kMs);
  EXPECT_EQ(clock.now_ns(), kT0 + 5 * kMs);
  clock.sleep_until_ns(kT0);  // in the past: no change
  EXPECT_EQ(clock.now_ns(), kT0 + 5 * kMs);
  clock.advance_ns(kMs);
  EXPECT_EQ(clock.now_ns(), kT0 + 6 * kMs);
}

TEST(LockstepClock, StandsWhileAnEnteredThreadWorksAndMovesToTheEarliestEndOnceAllSleep) {
  LockstepClock clock(kT0);
  const hal::ClockThread main_on_clock(clock);
  EXPECT_TRUE(clock.stepped());
  std::int64_t woke_at = 0;
  std::thread sleeper = hal::thread_on_clock(clock, [&] {
    clock.sleep_until_ns(kT0 + 10 * kMs);
    woke_at = clock.now_ns();
  });
  // This thread works (on the wall clock) while the other sleeps: the clock stands.
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_EQ(clock.now_ns(), kT0);
  clock.sleep_until_ns(kT0 + 4 * kMs);  // the earlier end: this thread wakes first, at its end
  EXPECT_EQ(clock.now_ns(), kT0 + 4 * kMs);
  clock.sleep_until_ns(kT0 + 25 * kMs);  // the other wakes at 10 ms, ends, and leaves
  EXPECT_EQ(clock.now_ns(), kT0 + 25 * kMs);
  sleeper.join();
  EXPECT_EQ(woke_at, kT0 + 10 * kMs);
}

TEST(LockstepClock, AThreadThatDidNotEnterIsWokenByTheEnteredThreadsSteps) {
  LockstepClock clock(kT0);
  std::atomic<bool> stop{false};
  std::atomic<int> ticks{0};
  std::thread ticker = hal::thread_on_clock(clock, [&] {
    while (!stop) {
      clock.sleep_for_ns(kMs);
      ++ticks;
    }
  });
  clock.sleep_until_ns(kT0 + 50 * kMs);  // this thread has not entered
  EXPECT_GE(clock.now_ns(), kT0 + 50 * kMs);
  // 1 ms steps brought it there; the step that woke this thread may not have counted itself yet.
  EXPECT_GE(ticks.load(), 49);
  stop = true;
  ticker.join();
  EXPECT_FALSE(clock.stepped());  // the ticker left
}

TEST(LockstepClock, TheLastEnteredThreadLeavingLetsAWaitingOneMoveItItself) {
  LockstepClock clock(kT0);
  std::atomic<bool> leave{false};
  std::thread worker = hal::thread_on_clock(clock, [&] {
    while (!leave) std::this_thread::sleep_for(std::chrono::milliseconds(1));  // works, never sleeps on the clock
  });
  std::thread waiter([&] { clock.sleep_until_ns(kT0 + 7 * kMs); });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(clock.now_ns(), kT0);  // held by the working thread
  leave = true;
  worker.join();
  waiter.join();
  EXPECT_EQ(clock.now_ns(), kT0 + 7 * kMs);
}

TEST(LockstepClock, AWaitForAnotherThreadsEventSeesItAtTheTimeItHappened) {
  LockstepClock clock(kT0);
  const hal::ClockThread main_on_clock(clock);
  std::atomic<bool> flag{false};
  std::thread setter = hal::thread_on_clock(clock, [&] {
    clock.sleep_until_ns(kT0 + 3 * kMs);
    flag = true;
    clock.notify_event();
  });
  const auto never = [](std::int64_t) -> bool {
    ADD_FAILURE() << "a stepped clock never blocks in the kernel";
    return false;
  };
  EXPECT_TRUE(hal::wait_until(
      clock, kT0 + 100 * kMs, [&] { return flag.load(); }, never));
  EXPECT_EQ(clock.now_ns(), kT0 + 3 * kMs);
  setter.join();
  // Nothing comes: false, at the deadline to the nanosecond, however long that takes on the wall.
  EXPECT_FALSE(hal::wait_until(
      clock, kT0 + 20 * kMs, [] { return false; }, never));
  EXPECT_EQ(clock.now_ns(), kT0 + 20 * kMs);
}

TEST(LockstepClock, APortReadWaitsOnTheClockForBytesAndTimesOutOnIt) {
  LockstepClock clock(kT0);
  const hal::ClockThread main_on_clock(clock);
  hal::PtyDevice device(clock);
  ASSERT_FALSE(device.open());
  hal::PosixSerialPort port(device.slave_path(), clock);
  ASSERT_FALSE(port.open({}));
  std::thread writer = hal::thread_on_clock(clock, [&] {
    clock.sleep_until_ns(kT0 + 2 * kMs);
    const std::array<std::uint8_t, 3> bytes{1, 2, 3};
    (void)device.write(bytes);
  });
  std::array<std::uint8_t, 8> got{};
  const auto r = port.read(got, std::chrono::milliseconds(100));
  EXPECT_FALSE(r.error);
  EXPECT_EQ(r.bytes, 3u);
  EXPECT_EQ(clock.now_ns(), kT0 + 2 * kMs);  // woken by the write itself
  writer.join();
  // The device's side waits the same way: nothing from the host within 40 ms of the clock.
  const std::int64_t before = clock.now_ns();
  const auto none = device.read(got, std::chrono::milliseconds(40));
  EXPECT_FALSE(none.error);
  EXPECT_EQ(none.bytes, 0u);
  EXPECT_EQ(clock.now_ns(), before + 40 * kMs);
}

}  // namespace
}  // namespace lapnav::sim
