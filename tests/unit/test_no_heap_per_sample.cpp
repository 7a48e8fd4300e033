// The tracker threads must not allocate in steady state (docs/architecture.md "The real-time loop"):
// after warm-up, reads that return samples allocate nothing on the reading thread.
#include <gtest/gtest.h>

#include <cstdlib>
#include <new>

#include "emulator_rig.hpp"
#include "lapnav/emtracker/aurora_tracker.hpp"
#include "lapnav/emtracker/bird_tracker.hpp"
#include "lapnav/hal/posix_serial_port.hpp"
#include "lapnav/sim/aurora_emulator.hpp"
#include "lapnav/sim/bird_emulator.hpp"

namespace {
thread_local bool t_counting = false;
thread_local long t_allocations = 0;
}  // namespace

// Counts allocations made on the test's own thread (the emulator thread allocates freely).
void* operator new(std::size_t n) {
  if (t_counting) ++t_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

using namespace lapnav;

namespace {
// Reads until `want` calls returned samples, counting allocations on the way.
long allocations_over_reads(emtracker::Tracker& tracker, int want, int& got) {
  std::array<core::ToolSample, 16> buf;
  got = 0;
  t_allocations = 0;
  t_counting = true;
  for (int tries = 0; got < want && tries < 10 * want; ++tries) {
    auto r = tracker.read(buf);
    if (r && r.value() > 0) ++got;
    hal::monotonic_clock().sleep_for_ns(5 * hal::kNsPerMs);
  }
  t_counting = false;
  return t_allocations;
}
}  // namespace

TEST(NoHeapPerSample, AuroraBxReads) {
  EmulatorRig<sim::AuroraEmulator, sim::AuroraEmulatorConfig> rig({.tools = 4});
  hal::PosixSerialPort port(rig.emulator.port_path());
  emtracker::AuroraTracker tracker(port, hal::monotonic_clock(), {.baud = 921600});
  ASSERT_TRUE(tracker.open());
  ASSERT_TRUE(tracker.start());
  int got = 0;
  allocations_over_reads(tracker, 5, got);  // warm-up
  EXPECT_EQ(allocations_over_reads(tracker, 40, got), 0);
  EXPECT_EQ(got, 40);
  tracker.stop();
}

TEST(NoHeapPerSample, BirdStreamAndPointReads) {
  for (bool stream : {true, false}) {
    EmulatorRig<sim::BirdEmulator, sim::BirdEmulatorConfig> rig({.birds = 2});
    hal::PosixSerialPort port(rig.emulator.port_path());
    emtracker::BirdTracker tracker(port, hal::monotonic_clock(), {.birds = 2, .stream = stream, .autoconfig_ms = 10});
    ASSERT_TRUE(tracker.open());
    ASSERT_TRUE(tracker.start());
    int got = 0;
    allocations_over_reads(tracker, 5, got);
    EXPECT_EQ(allocations_over_reads(tracker, 40, got), 0) << (stream ? "stream" : "point");
    EXPECT_EQ(got, 40);
    tracker.stop();
  }
}

TEST(NoHeapPerSample, TheCounterSeesAnAllocation) {  // so the tests above can fail
  t_allocations = 0;
  t_counting = true;
  auto* v = new std::vector<int>(100);
  t_counting = false;
  delete v;
  EXPECT_EQ(t_allocations, 2);
}
