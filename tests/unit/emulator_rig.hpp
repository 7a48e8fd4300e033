#pragma once
// A simulated device serving its pty from a thread for the length of a test, on the clock the
// test gives it (a lockstep clock, or the monotonic one). The test's thread and the device's
// take part in a lockstep clock's steps (sim/lockstep_clock.hpp) for the rig's life: so every
// port the test reads on that clock waits on it too (hal::PosixSerialPort's clock).
#include <gtest/gtest.h>

#include <atomic>
#include <optional>
#include <thread>

#include "lapnav/hal/clock.hpp"

template <class Emulator, class Config>
struct EmulatorRig {
  explicit EmulatorRig(Config cfg, const lapnav::hal::Clock& clock = lapnav::hal::monotonic_clock())
      : emulator(clock, std::move(cfg)) {
    test_on_clock.emplace(clock);
    EXPECT_FALSE(emulator.open());
    thread = lapnav::hal::thread_on_clock(clock, [this] { emulator.run(stop); });
  }
  ~EmulatorRig() {
    test_on_clock.reset();  // the join below is a wait the clock cannot see
    stop = true;
    thread.join();
  }
  std::optional<lapnav::hal::ClockThread> test_on_clock;
  Emulator emulator;
  std::atomic<bool> stop{false};
  std::thread thread;
};
