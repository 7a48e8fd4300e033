// The Aurora driver against real Aurora sessions recorded by IGSTK (docs/formats.md "IGSTK serial captures"),
// replayed through a pty: it must walk each recorded session and emit exactly the samples
// the recorded TX replies hold.
#include <gtest/gtest.h>

#include <filesystem>

#include "emulator_rig.hpp"
#include "lapnav/emtracker/aurora_tracker.hpp"
#include "lapnav/hal/posix_serial_port.hpp"
#include "lapnav/sim/ndi_capture_replay.hpp"

using namespace lapnav;
namespace ndi = emtracker::ndi;
namespace fs = std::filesystem;

namespace {
const fs::path kStreams = fs::path(LAPNAV_SHARED_DATA) / "serial/igstk_ndi_ascension_streams";

// The recorded TX:0001 replies of the first session (before the log's second INIT).
std::vector<ndi::TrackingReply> recorded_tx(const io::SerialCapture& cap) {
  std::vector<ndi::TrackingReply> out;
  int inits = 0;
  for (const auto& ex : cap.exchanges) {
    const std::string cmd(ex.command.begin(), ex.command.end());
    if (cmd.rfind("INIT:", 0) == 0 && ++inits > 1) break;
    if (cmd.rfind("TX:0001", 0) != 0) continue;
    std::string line(ex.receives.front().begin(), ex.receives.front().end() - 1);  // without CR
    ndi::TrackingReply r;
    EXPECT_EQ(ndi::parse_tx(ndi::check_reply_line(line).payload, r), ndi::ParseError::ok);
    out.push_back(r);
  }
  return out;
}
}  // namespace

class CaptureReplay : public testing::TestWithParam<const char*> {};

TEST_P(CaptureReplay, AuroraDriverReproducesTheRecordedSession) {
  const fs::path capture = kStreams / GetParam();
  if (!fs::exists(capture)) GTEST_SKIP() << "needs the data set " << capture.string();
  auto cap = io::read_serial_capture(capture, io::CaptureEncoding::escaped);
  ASSERT_TRUE(cap);
  const auto expected = recorded_tx(cap.value());
  ASSERT_GE(expected.size(), 5u);
  std::vector<std::uint8_t> handles;
  for (std::size_t i = 0; i < expected[0].count; ++i) handles.push_back(expected[0].handles[i].handle);

  EmulatorRig<sim::NdiCaptureReplay, io::SerialCapture> rig(cap.value());
  hal::PosixSerialPort port(rig.emulator.port_path());
  // The recorded host stayed at 9600 baud and polled TX with option 0x0001.
  emtracker::AuroraTracker tracker(port, hal::monotonic_clock(),
                                   {.baud = 9600, .use_bx = false, .reply_option = 0x0001});
  const auto opened = tracker.open();
  ASSERT_TRUE(opened) << opened.error().message;
  EXPECT_EQ(tracker.enabled_handles(), handles);
  ASSERT_TRUE(tracker.start());
  // Answered by name, not exact command: VER:4 (recorded VER:0), PHSR:04 (recorded PHSR:00)
  // and a reference tool (type 01), which we enable as static (S) where IGSTK sent D.
  EXPECT_LE(rig.emulator.substitutions(), 3u);

  std::array<core::ToolSample, 16> buf;
  std::size_t ok = 0, missing = 0;
  std::uint32_t last_frame = 0;
  for (std::size_t k = 0; k < expected.size(); ++k) {
    const auto& want = expected[k];
    auto r = tracker.read(buf);
    ASSERT_TRUE(r) << "reply " << k << ": " << r.error().message;
    // The recorded host polled faster than the device measured: a repeated frame is not emitted.
    if (k > 0 && static_cast<std::int32_t>(want.handles[0].frame - last_frame) <= 0) {
      EXPECT_EQ(r.value(), 0u) << "reply " << k << " repeats frame " << want.handles[0].frame;
      continue;
    }
    last_frame = want.handles[0].frame;
    ASSERT_EQ(r.value(), want.count) << "reply " << k << " frame " << want.handles[0].frame;
    for (std::size_t i = 0; i < want.count; ++i) {
      const auto& h = want.handles[i];
      const auto& s = buf[i];
      EXPECT_EQ(s.tool_name(), ndi::hex2(h.handle));
      EXPECT_EQ(s.device_frame, h.frame);
      EXPECT_EQ(s.device_flags, h.port_status);
      if (h.state == ndi::HandleState::valid) {
        ++ok;
        EXPECT_EQ(s.status, core::ToolStatus::ok);
        EXPECT_EQ(s.position_mm, Eigen::Vector3d(h.t_mm[0], h.t_mm[1], h.t_mm[2]));
        EXPECT_EQ(s.orientation.coeffs(), Eigen::Quaterniond(h.q[0], h.q[1], h.q[2], h.q[3]).coeffs());
        EXPECT_EQ(*s.quality, h.rms);
      } else {
        ++missing;
        EXPECT_EQ(s.status, core::ToolStatus::missing);
        EXPECT_FALSE(s.has_position);
      }
    }
  }
  EXPECT_GT(ok + missing, 0u);  // 09_28 saw its tools only as MISSING
  EXPECT_EQ(tracker.counters().crc_errors + tracker.counters().malformed, 0u);
  tracker.stop();
}

INSTANTIATE_TEST_SUITE_P(IgstkAurora, CaptureReplay,
                         testing::Values("aurora_stream_multichan_11_11_2005.txt", "aurora_stream_11_05_2005.txt",
                                         "aurora_stream_09_28_2005.txt"));
