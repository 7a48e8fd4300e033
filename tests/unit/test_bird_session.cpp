// The MiniBird driver against the simulated bird over a real pty, every pose compared with
// the emulator's truth for that record, in point and stream mode, one bird and a flock. Each
// session runs on a lockstep clock that the test's thread and the emulator's step together
// (emulator_rig.hpp), so a stream's rate and a timeout's length do not depend on the load.
#include <gtest/gtest.h>

#include "emulator_rig.hpp"
#include "line_signal_port.hpp"

#include <atomic>
#include <thread>

#include "lapnav/emtracker/bird_tracker.hpp"
#include "lapnav/emtracker/link_supervisor.hpp"
#include "lapnav/hal/posix_serial_port.hpp"
#include "lapnav/sim/bird_emulator.hpp"
#include "lapnav/sim/lockstep_clock.hpp"

using namespace lapnav;
namespace bird = emtracker::bird;

namespace {
using Rig = EmulatorRig<sim::BirdEmulator, sim::BirdEmulatorConfig>;

// 14 bits over +-36 in: 0.11 mm steps, rounded; quaternion words 1/8192; angles 180/8192 deg.
constexpr double kPosTol = 0.5 * 914.4 * 4 / 32768 * 1.7321 + 1e-9;
constexpr double kRotTol = 1.5e-3;

// Samples from `seconds` of tracking; each must equal one record the bird sent. The driver
// counts records from the start of tracking; the bird counts from power-up, and the POINT
// the driver sends while opening (to end any stream) costs one record, so the bird's number
// is the driver's plus one. Lost bytes can only make the driver fall further behind, so the
// search looks forward from there.
int track(Rig& rig, emtracker::LinkSupervisor& sup, const hal::Clock& clock, double seconds, int window,
          double pos_tol = kPosTol) {
  std::array<core::ToolSample, 16> buf;
  const std::int64_t end = clock.now_ns() + static_cast<std::int64_t>(seconds * hal::kNsPerS);
  int matched = 0;
  while (clock.now_ns() < end) {
    const std::size_t n = sup.poll(buf);
    for (std::size_t i = 0; i < n; ++i) {
      const auto& s = buf[i];
      const int address = std::stoi(std::string(s.tool_name().substr(4)));
      bool found = false;
      for (int k = 0; k <= window && !found; ++k) {
        const auto truth = rig.emulator.reported_pose(address, s.device_frame + static_cast<std::uint32_t>(k));
        found = (!s.has_position || (s.position_mm - truth.position_mm).norm() <= pos_tol) &&
                (!s.has_orientation || s.orientation.angularDistance(truth.orientation) <= kRotTol);
      }
      EXPECT_TRUE(found) << s.tool_name() << " record " << s.device_frame << " matches nothing the bird sent";
      matched += found;
    }
  }
  return matched;
}
}  // namespace

TEST(BirdSession, StreamedPositionQuaternionRecordsMatchTheTruth) {
  sim::LockstepClock clock;
  Rig rig({.birds = 1, .seed = 9}, clock);
  hal::PosixSerialPort port(rig.emulator.port_path(), clock);
  emtracker::BirdTracker tracker(port, clock, {.baud = 115200});
  emtracker::LinkSupervisor sup(tracker, clock);
  ASSERT_TRUE(sup.connect()) << sup.last_error().value_or(core::Error{}).message;
  const int n = track(rig, sup, clock, 1.0, 1);
  sup.shutdown();
  EXPECT_GT(n, 120);  // 144 Hz
  EXPECT_EQ(tracker.counters().resyncs + tracker.counters().malformed, 0u);
}

TEST(BirdSession, FlockOfThreeInGroupModeEveryFormat) {
  sim::LockstepClock clock;
  for (auto format : {bird::RecordFormat::position_angles, bird::RecordFormat::position_matrix,
                      bird::RecordFormat::position_quaternion}) {
    Rig rig({.birds = 3, .seed = 4, .extended_range = true}, clock);
    hal::PosixSerialPort port(rig.emulator.port_path(), clock);
    emtracker::BirdTracker tracker(port, clock, {.birds = 3, .format = format, .autoconfig_ms = 10});
    emtracker::LinkSupervisor sup(tracker, clock);
    ASSERT_TRUE(sup.connect());
    EXPECT_DOUBLE_EQ(tracker.full_scale_mm(2), 72 * 25.4);
    const int n = track(rig, sup, clock, 0.5, 1, 2 * kPosTol);  // the 72 in range doubles the step
    sup.shutdown();
    EXPECT_GT(n, 3 * 50) << bird::to_string(format);
  }
}

TEST(BirdSession, PointModeAnswersOneRecordPerBirdPerRead) {
  sim::LockstepClock clock;
  Rig rig({.birds = 2, .seed = 2}, clock);
  hal::PosixSerialPort port(rig.emulator.port_path(), clock);
  emtracker::BirdTracker tracker(port, clock, {.birds = 2, .stream = false, .autoconfig_ms = 10});
  ASSERT_TRUE(tracker.open());
  ASSERT_TRUE(tracker.start());
  std::array<core::ToolSample, 16> buf;
  for (int i = 0; i < 20; ++i) {
    auto r = tracker.read(buf);
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_EQ(r.value(), 2u);
    for (std::size_t k = 0; k < 2; ++k) {
      const auto truth = rig.emulator.reported_pose(
          static_cast<int>(k + 1), buf[k].device_frame + (k == 0 ? 1 : 0));  // bird 1 answered the opening POINT
      EXPECT_LE((buf[k].position_mm - truth.position_mm).norm(), kPosTol);
    }
  }
  tracker.stop();
}

TEST(BirdSession, LostBytesAndGarbageCostRecordsNeverCorrectness) {
  sim::LockstepClock clock;
  sim::BirdEmulatorConfig cfg{.birds = 2, .seed = 6};
  cfg.faults = sim::parse_fault_spec("drop=0.05,garbage=0.03").value();
  Rig rig(cfg, clock);
  hal::PosixSerialPort port(rig.emulator.port_path(), clock);
  emtracker::BirdTracker tracker(port, clock, {.birds = 2, .autoconfig_ms = 10});
  emtracker::LinkSupervisor sup(tracker, clock);
  ASSERT_TRUE(sup.connect());
  const int n = track(rig, sup, clock, 1.5, 400);
  sup.shutdown();
  EXPECT_GT(tracker.counters().resyncs + tracker.counters().malformed, 0u);
  EXPECT_GT(n, 2 * 150);
}

TEST(BirdSession, RtsResetRestartsABirdLeftStreaming) {
  sim::LockstepClock clock;
  Rig rig({.birds = 1, .seed = 14}, clock);
  {  // an earlier session started a stream and went away without stopping it
    hal::PosixSerialPort earlier(rig.emulator.port_path(), clock);
    ASSERT_FALSE(earlier.open({115200, false}));
    const std::uint8_t stream = '@';
    earlier.write({&stream, 1});
    clock.sleep_for_ns(100 * hal::kNsPerMs);
  }
  LineSignalPort port(rig.emulator.port_path(), rig.emulator, clock);
  emtracker::BirdTracker tracker(port, clock, {.rts_reset_ms = 20, .wake_ms = 50});
  ASSERT_TRUE(tracker.open());
  EXPECT_EQ(port.rts_changes, 2);  // high (reset), then low (run)
  ASSERT_TRUE(tracker.start());
  std::array<core::ToolSample, 16> buf;
  auto r = tracker.read(buf);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_GT(r.value(), 0u);
  // After the reset the bird counts records from 0; the opening POINT took record 0.
  const auto truth = rig.emulator.reported_pose(1, buf[0].device_frame + 1);
  EXPECT_LE((buf[0].position_mm - truth.position_mm).norm(), kPosTol);
  tracker.stop();
}

TEST(BirdSession, WrongBaudIsReportedAsNoAnswer) {
  sim::LockstepClock clock;
  Rig rig({.birds = 1, .baud = 38400}, clock);
  hal::PosixSerialPort port(rig.emulator.port_path(), clock);
  emtracker::BirdTracker tracker(port, clock, {.baud = 115200, .command_timeout_ms = 200});
  const auto s = tracker.open();
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().kind, core::ErrorKind::no_answer);
  EXPECT_NE(s.error().message.find("DIP-switch"), std::string::npos);
  tracker.stop();
}
