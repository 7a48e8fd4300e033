// The serial replay device against a real host port on a pty, on the lockstep clock: the
// recorded reads arrive at their recorded offsets from the host's first command, the host's
// bytes are checked against the recording, and a recorded cable pull is played as one.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <thread>

#include "lapnav/hal/posix_serial_port.hpp"
#include "lapnav/sim/lockstep_clock.hpp"
#include "lapnav/sim/serial_replay.hpp"

namespace lapnav::sim {
namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kT0 = 50'000'000'123;  // the recording's clock: another origin than the replay's

std::span<const std::uint8_t> bytes(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

struct Rig {
  explicit Rig(std::vector<RecordedSerialEvent> events)
      : link((std::filesystem::temp_directory_path() / ("lapnav-test-replay-" + std::to_string(getpid()))).string()),
        device(clock, std::move(events), link) {
    EXPECT_FALSE(device.open());
    thread = hal::thread_on_clock(clock, [this] { device.run(stop); });
  }
  ~Rig() {
    on_clock.reset();
    stop = true;
    thread.join();
  }
  // What the host reads within `timeout_ms`, and when the last read returned.
  std::string read(int timeout_ms, std::int64_t* at = nullptr) {
    std::string got;
    const std::int64_t deadline = clock.now_ns() + timeout_ms * kMs;
    std::uint8_t buf[256];
    while (clock.now_ns() < deadline && (got.empty() || got.back() != '\r')) {
      const auto r = port->read(buf, std::chrono::milliseconds(1));
      if (r.error) return "error: " + r.error.message();
      if (r.bytes > 0 && at) *at = clock.now_ns();
      got.append(reinterpret_cast<const char*>(buf), r.bytes);
    }
    return got;
  }
  hal::PosixSerialPort& open_host() {
    port = std::make_unique<hal::PosixSerialPort>(link, clock);
    EXPECT_FALSE(port->open({115200, false}));
    return *port;
  }

  LockstepClock clock;
  std::optional<hal::ClockThread> on_clock{std::in_place, clock};  // the host's part in the clock
  std::string link;
  SerialReplay device;
  std::atomic<bool> stop{false};
  std::thread thread;
  std::unique_ptr<hal::PosixSerialPort> port;
};

std::vector<RecordedSerialEvent> exchange() {
  SerialEventsBuilder b;
  b.event(kT0 - 10 * kMs, "open", false);  // as the driver opened its port: nothing to play
  b.wrote(kT0, bytes("INIT \r"));
  b.read(kT0 + 3 * kMs, bytes("OKA"));
  b.read(kT0 + 5 * kMs, bytes("YA896\r"));
  b.wrote(kT0 + 100 * kMs, bytes("VER:4"));
  b.wrote(kT0 + 100 * kMs, bytes("\r"));  // two writes of the driver, which the pty may join
  b.read(kT0 + 112 * kMs, bytes("AURORA\r"));
  return b.take();
}

TEST(SerialReplay, RepliesComeAtTheirRecordedOffsetsFromTheFirstCommand) {
  Rig rig(exchange());
  auto& port = rig.open_host();
  rig.clock.sleep_for_ns(777 * kMs + 5);  // the replay starts later than the recording did
  const std::int64_t sent = rig.clock.now_ns();
  ASSERT_EQ(port.write(bytes("INIT \r")).bytes, 6u);
  std::int64_t at = 0;
  EXPECT_EQ(rig.read(50, &at), "OKAYA896\r");
  ASSERT_TRUE(rig.device.offset_ns());
  const std::int64_t offset = *rig.device.offset_ns();
  EXPECT_EQ(offset % 1000, 0);  // whole microseconds, as video timestamps are
  EXPECT_LE(std::abs(sent - kT0 - offset), 1000);
  EXPECT_EQ(at, kT0 + 5 * kMs + offset);
  rig.clock.sleep_until_ns(kT0 + 100 * kMs + offset);
  ASSERT_EQ(port.write(bytes("VER:4\r")).bytes, 6u);
  EXPECT_EQ(rig.read(50, &at), "AURORA\r");
  EXPECT_EQ(at, kT0 + 112 * kMs + offset);
  EXPECT_EQ(rig.device.diverged(), "");
  rig.clock.sleep_for_ns(kMs);  // the clock moves once the device, done with its last event, waits
  EXPECT_EQ(rig.device.events_played(), 6u);
}

TEST(SerialReplay, BytesOtherThanTheRecordingsSilenceItAndSayWhere) {
  Rig rig(exchange());
  auto& port = rig.open_host();
  ASSERT_EQ(port.write(bytes("INIT \r")).bytes, 6u);
  EXPECT_EQ(rig.read(50), "OKAYA896\r");
  ASSERT_EQ(port.write(bytes("VER:3\r")).bytes, 6u);
  EXPECT_EQ(rig.read(300), "");  // no answer: the recording's is for another command
  std::int64_t when = 0;
  EXPECT_EQ(rig.device.diverged(&when),
            "the driver wrote 'VER:3' where the recording has 'VER:4', 0.100 s into the recorded line");
  EXPECT_GT(when, 0);
}

TEST(SerialReplay, ARecordedCablePullClosesTheLineUntilTheDriverOpenedItAgain) {
  SerialEventsBuilder b;
  b.wrote(kT0, bytes("BX\r"));
  b.read(kT0 + 2 * kMs, bytes("one\r"));
  b.event(kT0 + 500 * kMs, "read_error", true);  // the cable pulled
  b.event(kT0 + 500 * kMs, "close", false);
  b.event(kT0 + 600 * kMs, "open", true);  // the driver's tries while it is out
  b.event(kT0 + 800 * kMs, "open", true);
  b.event(kT0 + 1200 * kMs, "open", false);  // back
  b.wrote(kT0 + 1300 * kMs, bytes("BX\r"));
  b.read(kT0 + 1302 * kMs, bytes("two\r"));
  Rig rig(b.take());
  auto& port = rig.open_host();
  ASSERT_EQ(port.write(bytes("BX\r")).bytes, 3u);
  EXPECT_EQ(rig.read(50), "one\r");
  const std::int64_t offset = *rig.device.offset_ns();
  EXPECT_EQ(rig.read(1000).substr(0, 6), "error:");
  EXPECT_GE(rig.clock.now_ns(), kT0 + 500 * kMs + offset);
  EXPECT_LE(rig.clock.now_ns(), kT0 + 502 * kMs + offset);
  port.close();
  rig.clock.sleep_until_ns(kT0 + 800 * kMs + offset);
  EXPECT_TRUE(port.open({115200, false}));  // still out
  rig.clock.sleep_until_ns(kT0 + 1200 * kMs + offset);
  ASSERT_FALSE(port.open({115200, false}));
  rig.clock.sleep_until_ns(kT0 + 1300 * kMs + offset);
  ASSERT_EQ(port.write(bytes("BX\r")).bytes, 3u);
  EXPECT_EQ(rig.read(50), "two\r");
  EXPECT_EQ(rig.device.diverged(), "");
}

}  // namespace
}  // namespace lapnav::sim
