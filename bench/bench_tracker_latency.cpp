// Time from the last byte of a reply leaving the (simulated) device to the driver's samples
// being available, through a real pty, against a baseline measured in the same run: one byte
// through the same kind of pty to a poll()ing reader. Also prints the wire time the reply
// would take at 115200 and 921600 baud, which a pty does not have. Goal: under
// 0.2 ms from last byte to sample. Writes build/reports/tracker_latency.csv.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>

#include "lapnav/emtracker/aurora_tracker.hpp"
#include "lapnav/emtracker/bird_tracker.hpp"
#include "lapnav/emtracker/ndi_codec.hpp"
#include "lapnav/hal/posix_serial_port.hpp"
#include "lapnav/sim/aurora_emulator.hpp"
#include "lapnav/sim/bird_emulator.hpp"

using namespace lapnav;

namespace {
const hal::Clock& kClock = hal::monotonic_clock();

struct Stats {
  double p50_us, p99_us, max_us;
};
Stats stats(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return {v[v.size() / 2], v[v.size() * 99 / 100], v.back()};
}

// One byte device -> host through a pty: the floor any serial driver sits on.
std::vector<double> pty_baseline(int n) {
  hal::PtyDevice dev;
  dev.open();
  hal::PosixSerialPort port(dev.slave_path());
  port.open({115200, false});
  std::vector<double> us;
  std::uint8_t b = 0x55, in[16];
  for (int i = 0; i < n; ++i) {
    std::atomic<std::int64_t> sent{0};
    std::thread writer([&] {
      kClock.sleep_for_ns(200'000);
      sent = kClock.now_ns();
      dev.write({&b, 1});
    });
    port.read(in, std::chrono::milliseconds(100));
    const std::int64_t got = kClock.now_ns();
    writer.join();
    us.push_back(static_cast<double>(got - sent) / 1e3);
  }
  return us;
}

template <class Emulator>
std::vector<double> driver_latency(emtracker::Tracker& tracker, Emulator& emulator, int n) {
  std::atomic<bool> stop{false};
  std::thread t([&] { emulator.run(stop); });
  std::vector<double> us;
  std::array<core::ToolSample, 16> buf;
  if (tracker.open() && tracker.start()) {
    while (static_cast<int>(us.size()) < n) {
      auto r = tracker.read(buf);
      const std::int64_t available = kClock.now_ns();
      if (r && r.value() > 0) us.push_back(static_cast<double>(available - emulator.last_write_ns()) / 1e3);
      kClock.sleep_for_ns(3 * hal::kNsPerMs);
    }
  }
  tracker.stop();
  stop = true;
  t.join();
  return us;
}
}  // namespace

int main() {
  constexpr int kN = 200;
  spdlog::set_level(spdlog::level::warn);
  std::filesystem::create_directories("build/reports");
  std::FILE* csv = std::fopen("build/reports/tracker_latency.csv", "w");
  std::fprintf(csv, "case,reply_bytes,p50_us,p99_us,max_us,p50_ratio_to_pty_baseline,wire_us_115200,wire_us_921600\n");
  const Stats base = stats(pty_baseline(kN));
  std::printf("%-26s %6s %8s %8s %8s %7s %10s %10s\n", "case", "bytes", "p50 us", "p99 us", "max us", "x pty",
              "wire@115k", "wire@921k");
  auto report = [&](const char* name, double bytes, const Stats& s) {
    const double w1 = bytes * 10 / 115200 * 1e6, w2 = bytes * 10 / 921600 * 1e6;
    std::printf("%-26s %6.0f %8.1f %8.1f %8.1f %7.2f %10.0f %10.0f\n", name, bytes, s.p50_us, s.p99_us, s.max_us,
                s.p50_us / base.p50_us, w1, w2);
    std::fprintf(csv, "%s,%.0f,%.1f,%.1f,%.1f,%.2f,%.1f,%.1f\n", name, bytes, s.p50_us, s.p99_us, s.max_us,
                 s.p50_us / base.p50_us, w1, w2);
  };
  report("pty_one_byte_baseline", 1, base);
  for (int tools : {1, 4, 8}) {
    sim::AuroraEmulatorConfig cfg{.tools = tools, .seed = 1};
    sim::AuroraEmulator emu(kClock, cfg);
    emu.open();
    hal::PosixSerialPort port(emu.port_path());
    emtracker::AuroraTracker tracker(port, kClock, {.baud = 921600});
    const auto us = driver_latency(tracker, emu, kN);
    if (us.empty()) continue;
    const std::string name = "aurora_bx_" + std::to_string(tools) + "_tools";
    report(name.c_str(), static_cast<double>(8 + 1 + 42 * tools + 2), stats(us));
  }
  {
    sim::BirdEmulatorConfig cfg{.birds = 1, .seed = 1};
    sim::BirdEmulator emu(kClock, cfg);
    emu.open();
    hal::PosixSerialPort port(emu.port_path());
    emtracker::BirdTracker tracker(port, kClock, {.baud = 115200});
    const auto us = driver_latency(tracker, emu, kN);
    if (!us.empty()) report("minibird_pos_quat_stream", 14, stats(us));
  }
  std::fclose(csv);
  return 0;
}
