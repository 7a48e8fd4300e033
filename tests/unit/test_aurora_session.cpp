// The Aurora driver against the simulated Aurora over a real pty: every pose it emits is
// compared with the emulator's truth for that frame, with and without injected faults.
// Every session runs on a lockstep clock that the test's thread (its polls and the driver) and
// the emulator's step together (emulator_rig.hpp): time moves only once both wait on it, the
// driver for a reply, the emulator for each reply's time on the wire or for the next command. So
// what they measure, a timeout's length included, does not depend on the machine's load.
#include <gtest/gtest.h>

#include "emulator_rig.hpp"
#include "line_signal_port.hpp"

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <thread>

#include "lapnav/emtracker/aurora_tracker.hpp"
#include "lapnav/emtracker/link_supervisor.hpp"
#include "lapnav/emtracker/poll_schedule.hpp"
#include "lapnav/hal/posix_serial_port.hpp"
#include "lapnav/sim/aurora_emulator.hpp"
#include "lapnav/sim/lockstep_clock.hpp"

using namespace lapnav;

namespace {

using Rig = EmulatorRig<sim::AuroraEmulator, sim::AuroraEmulatorConfig>;

struct Tally {
  int ok = 0, missing = 0, out_of_volume = 0, partial = 0;
  double max_position_error_mm = 0, max_rotation_error_rad = 0;
};

// Runs the supervisor for `seconds`, checking each sample against the truth.
Tally track(Rig& rig, emtracker::LinkSupervisor& sup, const hal::Clock& clock, double seconds, double pos_tol_mm,
            double rot_tol_rad) {
  Tally t;
  std::array<core::ToolSample, 16> buf;
  const std::int64_t end = clock.now_ns() + static_cast<std::int64_t>(seconds * hal::kNsPerS);
  while (clock.now_ns() < end) {
    const std::size_t n = sup.poll(buf);
    for (std::size_t i = 0; i < n; ++i) {
      const auto& s = buf[i];
      switch (s.status) {
        case core::ToolStatus::missing: ++t.missing; break;
        case core::ToolStatus::out_of_volume: ++t.out_of_volume; break;
        case core::ToolStatus::partial: ++t.partial; break;
        case core::ToolStatus::ok: ++t.ok; break;
        default: break;
      }
      if (!s.has_pose()) {
        EXPECT_FALSE(s.has_position);
        continue;
      }
      const auto handle = static_cast<std::uint8_t>(std::stoul(std::string(s.tool_name()), nullptr, 16));
      const auto truth = rig.emulator.reported_pose(handle, s.device_frame);
      EXPECT_TRUE(truth.has_value());
      if (!truth) continue;
      const double dp = (s.position_mm - truth->position_mm).norm();
      const double dr = s.orientation.angularDistance(truth->orientation);
      t.max_position_error_mm = std::max(t.max_position_error_mm, dp);
      t.max_rotation_error_rad = std::max(t.max_rotation_error_rad, dr);
      EXPECT_LE(dp, pos_tol_mm) << "tool " << s.tool_name() << " frame " << s.device_frame;
      EXPECT_LE(dr, rot_tol_rad) << "tool " << s.tool_name() << " frame " << s.device_frame;
    }
    clock.sleep_for_ns(20 * hal::kNsPerMs);  // polls at 50 Hz, faster than the 40 Hz frames
  }
  return t;
}

// TX carries 0.01 mm and 1e-4 per quaternion component; BX carries float32.
constexpr double kTxPosTol = 0.5 * 0.01 * 1.7320508075688772 + 1e-9;  // half a digit on each axis
constexpr double kTxRotTol = 4e-4;
constexpr double kBxPosTol = 1e-3;
constexpr double kBxRotTol = 1e-5;

}  // namespace

TEST(AuroraSession, BxPosesMatchTheEmulatorTruth) {
  sim::LockstepClock clock;
  Rig rig({.tools = 3, .seed = 42}, clock);
  hal::PosixSerialPort port(rig.emulator.port_path(), clock);
  emtracker::AuroraTracker tracker(port, clock, {.baud = 921600});
  emtracker::LinkSupervisor sup(tracker, clock);
  ASSERT_TRUE(sup.connect()) << sup.last_error().value_or(core::Error{}).message;
  EXPECT_EQ(tracker.enabled_handles().size(), 3u);
  EXPECT_NE(tracker.firmware().find("AURORA"), std::string::npos);
  const Tally t = track(rig, sup, clock, 1.5, kBxPosTol, kBxRotTol);
  sup.shutdown();
  EXPECT_GT(t.ok, 3 * 40);  // ~1.5 s at 40 Hz, three tools
  EXPECT_EQ(t.missing + t.out_of_volume, 0);
  const auto& c = tracker.counters();
  EXPECT_EQ(c.crc_errors + c.malformed + c.timeouts + c.link_losses, 0u);
  EXPECT_GT(c.duplicates, 0u);  // 50 Hz polling of a 40 Hz device sees repeated frames, never emitted
}

TEST(AuroraSession, SamplesAreDatedByTheFrameCounterNotByArrival) {
  sim::LockstepClock clock;
  Rig rig({.tools = 1, .seed = 9}, clock);
  hal::PosixSerialPort port(rig.emulator.port_path(), clock);
  emtracker::AuroraTracker tracker(port, clock, {.baud = 115200});
  emtracker::LinkSupervisor sup(tracker, clock);
  ASSERT_TRUE(sup.connect());
  std::array<core::ToolSample, 16> buf;
  std::vector<core::ToolSample> got;
  const std::int64_t end = clock.now_ns() + 2 * hal::kNsPerS;
  while (clock.now_ns() < end) {
    const std::size_t n = sup.poll(buf);
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    // With the reply's 8 ms on the wire: polls out of step with the 40 Hz frames.
    clock.sleep_for_ns(4 * hal::kNsPerMs);
  }
  ASSERT_GT(got.size(), 60u);
  // Spacing of consecutive samples against the frames between them (the emulator's frames
  // are exactly 40 Hz). Polls land anywhere in a 25 ms frame, so arrival spacing is off by
  // up to a poll period; the frame counter dates every sample to its frame. (The model's line
  // still steps down when an arrival sets a new minimum delay, by less than a millisecond.)
  std::vector<double> by_sample, by_receive;
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_LE(got[i].t_sample_ns, got[i].t_receive_ns);
    if (i < 10) continue;  // the first frames' arrivals are all the model has yet
    const double expected = static_cast<std::int32_t>(got[i].device_frame - got[i - 1].device_frame) * 25e6;
    by_sample.push_back(std::abs(static_cast<double>(got[i].t_sample_ns - got[i - 1].t_sample_ns) - expected));
    by_receive.push_back(std::abs(static_cast<double>(got[i].t_receive_ns - got[i - 1].t_receive_ns) - expected));
  }
  std::sort(by_sample.begin(), by_sample.end());
  std::sort(by_receive.begin(), by_receive.end());
  const auto pct = [](const std::vector<double>& v, double p) {
    return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
  };
  EXPECT_LT(pct(by_sample, 0.95), 1e4);  // 0.01 ms: one tick of the nominal line's rounding
  EXPECT_LT(pct(by_sample, 1.0), 1e6);   // 1 ms: the line's step
  EXPECT_GT(pct(by_receive, 0.5), 5e5);  // 0.5 ms
  EXPECT_GT(pct(by_receive, 1.0), 5e6);  // 5 ms
  EXPECT_EQ(tracker.counters().clock_suspect, 0u);
}

TEST(AuroraSession, PolledAtItsPollPeriodEachSampleIsDatedAtItsFrame) {
  // The tool moves 1 mm per ms along x on the host clock, so each reported position says when
  // its frame was measured. Polled at the frame rate, the samples were dated late by the phase
  // at which the polls happened to fall: anywhere from 0 to 25 ms, whatever the run.
  sim::LockstepClock clock;
  const std::int64_t base = clock.now_ns();
  sim::AuroraEmulatorConfig cfg{.tools = 1, .seed = 9, .jitter = {.position_sigma_mm = 0, .rotation_sigma_rad = 0}};
  cfg.motion = [base](int, std::int64_t t) {
    sim::Pose p;
    p.position_mm.x() = static_cast<double>(t - base) * 1e-6;
    return p;
  };
  Rig rig(cfg, clock);
  hal::PosixSerialPort port(rig.emulator.port_path(), clock);
  emtracker::AuroraTracker tracker(port, clock, {.baud = 115200});
  emtracker::LinkSupervisor sup(tracker, clock);
  ASSERT_TRUE(sup.connect());
  std::array<core::ToolSample, 16> buf;
  std::vector<double> late_ms;
  const std::int64_t start = clock.now_ns() + 12'500'000;  // half a frame after TSTART
  for (std::int64_t next = start; next < start + 3 * hal::kNsPerS; next += tracker.poll_period_ns()) {
    clock.sleep_until_ns(next);
    const std::size_t n = sup.poll(buf);
    if (clock.now_ns() < start + hal::kNsPerS) continue;  // the fit's first second: its window fills
    for (std::size_t i = 0; i < n; ++i)
      if (buf[i].has_position)
        late_ms.push_back(static_cast<double>(buf[i].t_sample_ns - base) * 1e-6 - buf[i].position_mm.x());
  }
  sup.shutdown();
  ASSERT_GT(late_ms.size(), 60u);
  std::sort(late_ms.begin(), late_ms.end());
  // ms. The emulator answers as it is asked, so once the fit's window has filled a sample is
  // dated to its frame within a tenth of a millisecond; while the window is young, within a few.
  // Dated by arrival, a poll at the frame rate from half a frame in would be 12.5 ms late.
  EXPECT_LT(late_ms[late_ms.size() / 2], 0.1);
  EXPECT_LT(late_ms.back(), 3.0);
  EXPECT_GT(late_ms.front(), -0.1);
}

namespace {
// What 4 s of polling read: frames skipped, gaps of more than 40 ms between the arrivals of
// consecutive new frames, and polls that found their frame repeated.
struct PolledFrames {
  int frames = 0, skipped = 0, long_gaps = 0;
  std::uint64_t repeats = 0;
};

PolledFrames poll_for_four_seconds(bool on_schedule) {
  sim::LockstepClock clock;
  Rig rig({.tools = 1, .seed = 11}, clock);
  hal::PosixSerialPort port(rig.emulator.port_path(), clock);
  emtracker::AuroraTracker tracker(port, clock, {.baud = 115200});
  emtracker::LinkSupervisor sup(tracker, clock);
  EXPECT_TRUE(sup.connect());
  emtracker::PollSchedule schedule = tracker.poll_schedule();
  std::array<core::ToolSample, 16> buf;
  std::vector<std::pair<std::uint32_t, std::int64_t>> frames;  // device frame, arrival
  const std::int64_t end = clock.now_ns() + 4 * hal::kNsPerS;
  while (clock.now_ns() < end) {
    const std::int64_t polled = clock.now_ns();
    const std::size_t n = sup.poll(buf);
    if (n > 0) frames.emplace_back(buf[0].device_frame, buf[0].t_receive_ns);
    clock.sleep_until_ns(on_schedule ? schedule.after_poll(polled, sup.repeated_frame(), clock.now_ns())
                                     : polled + tracker.poll_period_ns());
  }
  sup.shutdown();
  PolledFrames p{.frames = static_cast<int>(frames.size()), .repeats = tracker.counters().duplicates};
  for (std::size_t i = 1; i < frames.size(); ++i) {
    p.skipped += static_cast<int>(frames[i].first - frames[i - 1].first) - 1;
    p.long_gaps += frames[i].second - frames[i - 1].second > 40 * hal::kNsPerMs;
  }
  return p;
}
}  // namespace

TEST(AuroraSession, PolledOnItsScheduleEveryFrameIsReadWithinFortyMsOfTheOneBefore) {
  // Polled on the period alone, a poll now and then repeats its frame and the next new sample
  // arrives more than 40 ms after the last. The schedule polls a repeat again at once, so that
  // every gap stays under 40 ms and no frame is left unread.
  const PolledFrames by_period = poll_for_four_seconds(false);
  EXPECT_GT(by_period.repeats, 10u);
  EXPECT_GT(by_period.long_gaps, 5);
  const PolledFrames on_schedule = poll_for_four_seconds(true);
  EXPECT_GT(on_schedule.frames, 150);   // 40 Hz for 4 s
  EXPECT_GT(on_schedule.repeats, 10u);  // the repeats happened, and were polled again
  EXPECT_EQ(on_schedule.skipped, 0);
  EXPECT_EQ(on_schedule.long_gaps, 0);
}

TEST(AuroraSession, TxPosesMatchWithinTheAsciiQuantisationIncludingFiveDofSplitter) {
  sim::LockstepClock clock;
  Rig rig({.tools = 1, .dual_5dof = true, .seed = 7}, clock);
  hal::PosixSerialPort port(rig.emulator.port_path(), clock);
  emtracker::AuroraTracker tracker(port, clock, {.baud = 115200, .use_bx = false});
  emtracker::LinkSupervisor sup(tracker, clock);
  ASSERT_TRUE(sup.connect());
  // The splitter's second channel only appears after the first is initialised: all three found.
  EXPECT_EQ(tracker.enabled_handles().size(), 3u);
  const Tally t = track(rig, sup, clock, 1.0, kTxPosTol, kTxRotTol);
  sup.shutdown();
  EXPECT_GT(t.ok, 3 * 15);  // a TX reply for three tools is ~250 bytes, 22 ms at 115200 baud
}

TEST(AuroraSession, FaultsAreCountedAndNoWrongPoseEscapes) {
  sim::LockstepClock clock;
  sim::AuroraEmulatorConfig cfg{.tools = 2, .seed = 3};
  cfg.faults = sim::parse_fault_spec(
                   "crc=0.08,garbage=0.05,drop=0.05,late=0.05,error=0.06,missing=1:0.3,oov=1.3:0.3,partial=0.7:0.2")
                   .value();
  Rig rig(cfg, clock);
  hal::PosixSerialPort port(rig.emulator.port_path(), clock);
  emtracker::AuroraTracker tracker(port, clock, {.baud = 230400});
  emtracker::LinkSupervisor sup(tracker, clock, {.failed_reads_before_reconnect = 50});
  ASSERT_TRUE(sup.connect());
  const Tally t = track(rig, sup, clock, 3.0, kBxPosTol, kBxRotTol);
  sup.shutdown();
  const auto& c = tracker.counters();
  EXPECT_GT(c.crc_errors, 0u);
  EXPECT_GT(c.timeouts, 0u);
  EXPECT_GT(c.device_errors, 0u);
  ASSERT_TRUE(sup.last_error().has_value());  // the code and its meaning reach the user
  EXPECT_GT(t.missing, 0);
  EXPECT_GT(t.out_of_volume, 0);
  EXPECT_GT(t.partial, 0);
  EXPECT_GT(t.ok, 100);
}

TEST(AuroraSession, FrameCounterWrapsWithoutLosingOrRepeatingFrames) {
  sim::LockstepClock clock;
  Rig rig({.tools = 1, .seed = 8, .first_frame = 0xFFFFFFFFu - 20}, clock);  // wraps ~0.5 s in
  hal::PosixSerialPort port(rig.emulator.port_path(), clock);
  emtracker::AuroraTracker tracker(port, clock, {.baud = 115200});
  emtracker::LinkSupervisor sup(tracker, clock);
  ASSERT_TRUE(sup.connect());
  std::array<core::ToolSample, 16> buf;
  std::vector<std::uint32_t> frames;
  const std::int64_t end = clock.now_ns() + 1200 * hal::kNsPerMs;
  while (clock.now_ns() < end) {
    for (std::size_t i = 0, n = sup.poll(buf); i < n; ++i) {
      frames.push_back(buf[i].device_frame);
      const auto truth = rig.emulator.reported_pose(0x0A, buf[i].device_frame);
      EXPECT_LE((buf[i].position_mm - truth->position_mm).norm(), kBxPosTol);
    }
    clock.sleep_for_ns(20 * hal::kNsPerMs);
  }
  sup.shutdown();
  ASSERT_GT(frames.size(), 30u);
  EXPECT_GT(frames.front(), 0xFFFFFF00u);
  EXPECT_LT(frames.back(), 100u);  // past the wrap
  for (std::size_t i = 1; i < frames.size(); ++i)
    EXPECT_GT(static_cast<std::int32_t>(frames[i] - frames[i - 1]), 0) << "frame went backwards at " << i;
}

TEST(AuroraSession, SerialBreakRecoversADeviceLeftAtAnotherRate) {
  sim::LockstepClock clock;
  Rig rig({.tools = 2, .seed = 13, .initial_baud = 921600}, clock);  // an earlier session's rate
  LineSignalPort port(rig.emulator.port_path(), rig.emulator, clock);
  emtracker::AuroraTracker tracker(port, clock, {.baud = 115200, .probe_timeout_ms = 200});
  emtracker::LinkSupervisor sup(tracker, clock);
  ASSERT_TRUE(sup.connect()) << sup.last_error().value_or(core::Error{}).message;
  EXPECT_EQ(port.breaks, 1);  // the INIT probe at 9600 was garbled, the break reset the device
  const Tally t = track(rig, sup, clock, 0.6, kBxPosTol, kBxRotTol);
  sup.shutdown();
  EXPECT_GT(t.ok, 2 * 15);
}

TEST(AuroraSession, DeviceLeftAtAnotherRateIsReportedAsGarbled) {
  sim::LockstepClock clock;
  // A pty cannot carry the serial break that would reset it, so the driver must say what it saw.
  Rig rig({.tools = 1, .initial_baud = 115200}, clock);
  hal::PosixSerialPort port(rig.emulator.port_path(), clock);
  emtracker::AuroraTracker tracker(port, clock, {.probe_timeout_ms = 200, .reset_timeout_ms = 200});
  const auto s = tracker.open();
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().kind, core::ErrorKind::garbled);
  EXPECT_NE(s.error().message.find("do not decode at 9600 baud"), std::string::npos);
  tracker.stop();
}

TEST(AuroraSession, AToolPluggedInWhileTrackingIsSetUpAndTracked) {
  sim::LockstepClock clock;
  Rig rig({.tools = 1, .seed = 12, .hot_plug_s = 0.5}, clock);
  hal::PosixSerialPort port(rig.emulator.port_path(), clock);
  emtracker::AuroraTracker tracker(port, clock, {.baud = 115200});
  emtracker::LinkSupervisor sup(tracker, clock);
  ASSERT_TRUE(sup.connect());
  EXPECT_EQ(tracker.enabled_handles().size(), 1u);
  track(rig, sup, clock, 1.5, kBxPosTol, kBxRotTol);  // checks the new tool's poses too
  EXPECT_EQ(tracker.enabled_handles(), (std::vector<std::uint8_t>{0x0A, 0x0B}));
  std::array<core::ToolSample, 16> buf;
  std::size_t n = 0;
  for (int i = 0; i < 20 && n == 0; ++i) {
    n = sup.poll(buf);
    clock.sleep_for_ns(25 * hal::kNsPerMs);
  }
  sup.shutdown();
  ASSERT_EQ(n, 2u);
  EXPECT_EQ(buf[1].tool_name(), "0B");
  EXPECT_EQ(buf[1].status, core::ToolStatus::ok);
  EXPECT_EQ(tracker.counters().link_losses, 0u);
}

TEST(AuroraSession, ReconnectsAfterACablePull) {
  sim::LockstepClock clock;
  const std::string link =
      (std::filesystem::temp_directory_path() / ("lapnav-aurora-" + std::to_string(getpid()))).string();
  sim::AuroraEmulatorConfig cfg{.tools = 1, .seed = 5, .link = link};
  cfg.faults = sim::parse_fault_spec("unplug=0.5:0.4").value();
  Rig rig(cfg, clock);
  hal::PosixSerialPort port(link, clock);
  emtracker::AuroraTracker tracker(port, clock, {.baud = 115200});
  emtracker::LinkSupervisor sup(tracker, clock, {.initial_backoff_ns = 50 * hal::kNsPerMs});
  ASSERT_TRUE(sup.connect());
  const Tally t = track(rig, sup, clock, 2.5, kBxPosTol, kBxRotTol);
  sup.shutdown();
  EXPECT_EQ(rig.emulator.unplugs(), 1u);
  EXPECT_EQ(tracker.counters().link_losses, 1u);
  EXPECT_EQ(tracker.counters().reconnects, 1u);
  EXPECT_GT(t.ok, 40);  // tracking resumed after the pull
}

namespace {
// Opens the driver against an emulator built from `cfg`: what open() said, and which
// handles it enabled.
std::pair<core::Status, std::vector<std::uint8_t>> open_against(sim::AuroraEmulatorConfig cfg,
                                                                emtracker::AuroraConfig driver = {}) {
  sim::LockstepClock clock;
  Rig rig(std::move(cfg), clock);
  hal::PosixSerialPort port(rig.emulator.port_path(), clock);
  emtracker::AuroraTracker tracker(port, clock, driver);
  auto s = tracker.open();
  auto enabled = tracker.enabled_handles();
  tracker.stop();
  return {std::move(s), enabled};
}
}  // namespace

TEST(AuroraSession, ClearErrorsForTheCommonConnectionFailures) {
  sim::LockstepClock clock;
  {  // a port that does not exist
    hal::PosixSerialPort port("/dev/ttyLAPNAV-does-not-exist", clock);
    emtracker::AuroraTracker tracker(port, clock);
    const auto s = tracker.open();
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().kind, core::ErrorKind::port_not_found);
    EXPECT_NE(s.error().message.find("does not exist"), std::string::npos);
  }
  {                                          // a port nobody answers on
    const hal::ClockThread on_clock(clock);  // its waits step the clock: no device does
    hal::PtyDevice silent;
    ASSERT_FALSE(silent.open());
    hal::PosixSerialPort port(silent.slave_path(), clock);
    emtracker::AuroraTracker tracker(port, clock, {.probe_timeout_ms = 100, .reset_timeout_ms = 200});
    const auto s = tracker.open();
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().kind, core::ErrorKind::no_answer);
    EXPECT_NE(s.error().message.find("wrong port"), std::string::npos);
  }
  {  // the port is already in use
    Rig rig({.tools = 1}, clock);
    hal::PosixSerialPort first(rig.emulator.port_path(), clock), second(rig.emulator.port_path(), clock);
    ASSERT_FALSE(first.open({9600, false}));
    emtracker::AuroraTracker tracker(second, clock);
    const auto s = tracker.open();
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().kind, core::ErrorKind::port_busy);
  }
  sim::AuroraEmulatorConfig one_tool{.tools = 1}, two_tools{.tools = 2};
  {  // a tool without SROM: PINIT ERROR13, named in the message
    auto cfg = one_tool;
    cfg.faults.no_srom_handle = 0x0A;
    const auto [s, enabled] = open_against(cfg);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("port handle 0A: the tool could not be initialised (PINIT ERROR13)"),
              std::string::npos)
        << s.error().message;
    EXPECT_NE(s.error().message.find("SROM"), std::string::npos);
  }
  {  // a tool that enables on one handle and not on the other: tracking goes on with one
    auto cfg = two_tools;
    cfg.faults.no_tool_handle = 0x0B;
    const auto [s, enabled] = open_against(cfg);
    EXPECT_TRUE(s);
    EXPECT_EQ(enabled, (std::vector<std::uint8_t>{0x0A}));
  }
  {  // ... and on none: the message says which and why
    auto cfg = one_tool;
    cfg.faults.no_tool_handle = 0x0A;
    const auto [s, enabled] = open_against(cfg);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("port handle 0A: no tool is assigned to it (PENA ERROR0D)"), std::string::npos)
        << s.error().message;
  }
  {  // firmware that refuses 921600 baud (ERROR06): the message suggests a lower rate
    auto cfg = one_tool;
    cfg.max_baud = 115200;
    const auto [s, enabled] = open_against(cfg, {.baud = 921600});
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().kind, core::ErrorKind::unsupported);
    EXPECT_EQ(s.error().device_code, 0x06);
    EXPECT_NE(s.error().message.find("refused 921600 baud (COMM answered ERROR06)"), std::string::npos);
  }
  {  // a rate the Aurora has no code for
    const auto [s, enabled] = open_against(one_tool, {.baud = 460800});
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().kind, core::ErrorKind::unsupported);
  }
}
