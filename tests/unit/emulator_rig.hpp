#pragma once
// A simulated device serving its pty from a thread for the length of a test.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "lapnav/hal/clock.hpp"

template <class Emulator, class Config>
struct EmulatorRig {
  explicit EmulatorRig(Config cfg) : emulator(lapnav::hal::monotonic_clock(), std::move(cfg)) {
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
