#pragma once
// A simulated device serving its pty from a thread for the length of a test, on the clock the
// test gives it (the test's lockstep clock, or the monotonic one).
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "lapnav/hal/clock.hpp"

template <class Emulator, class Config>
struct EmulatorRig {
  explicit EmulatorRig(Config cfg, const lapnav::hal::Clock& clock = lapnav::hal::monotonic_clock())
      : emulator(clock, std::move(cfg)) {
    EXPECT_FALSE(emulator.open());
    thread = std::thread([this] { emulator.run(stop); });
  }
  ~EmulatorRig() {
    stop = true;
    thread.join();
  }
  Emulator emulator;
  std::atomic<bool> stop{false};
  std::thread thread;
};
