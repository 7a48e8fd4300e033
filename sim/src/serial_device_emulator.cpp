#include "lapnav/sim/serial_device_emulator.hpp"

#include <algorithm>
#include <array>

#include "lapnav/sim/trajectory.hpp"

namespace lapnav::sim {

SerialDeviceEmulator::SerialDeviceEmulator(const hal::Clock& clock, FaultSpec faults, std::uint64_t seed,
                                           std::optional<std::string> link)
    : clock_(clock), faults_(faults), pty_(clock), link_(std::move(link)), seed_(seed) {}

std::error_code SerialDeviceEmulator::open() { return pty_.open(link_); }

bool SerialDeviceEmulator::chance(double p) { return p > 0 && uniform01(seed_, 77, draws_++, 0) < p; }

std::uint64_t SerialDeviceEmulator::random_u64() {
  return static_cast<std::uint64_t>(uniform01(seed_, 78, draws_++, 0) * 18446744073709551615.0);
}

void SerialDeviceEmulator::tracking_started(std::int64_t now_ns) {
  if (tracking_start_ns_ < 0) tracking_start_ns_ = now_ns;
}

double SerialDeviceEmulator::tracking_seconds(std::int64_t now_ns) const {
  return tracking_start_ns_ < 0 ? -1.0 : static_cast<double>(now_ns - tracking_start_ns_) / hal::kNsPerS;
}

void SerialDeviceEmulator::send(std::span<const std::uint8_t> bytes) {
  if (!pty_.is_open()) return;
  std::vector<std::uint8_t> wire(bytes.begin(), bytes.end());
  if (pty_.host_baud() != device_baud()) {
    // At the wrong rate the host's UART samples nonsense: every byte arrives changed.
    for (auto& b : wire) b = static_cast<std::uint8_t>((b * 37u + 0x5B) ^ 0xA6);
  }
  // A pty has no wire time; a UART takes 10 bits a byte, which the host's drivers take off a
  // reply's arrival when they date it (at 115200 baud an Aurora's BX reply for two tools takes
  // 8 ms). So the bytes are written as they would arrive, in chunks of the wire time they take.
  constexpr std::size_t kChunk = 16;
  const std::int64_t ns_per_byte = 10 * hal::kNsPerS / std::max(device_baud(), 1);
  for (std::size_t at = 0; at < wire.size(); at += kChunk) {
    const std::size_t n = std::min(kChunk, wire.size() - at);
    clock_.sleep_for_ns(static_cast<std::int64_t>(n) * ns_per_byte);
    if (at + n == wire.size()) last_write_ns_.store(clock_.now_ns(), std::memory_order_release);
    pty_.write({wire.data() + at, n});
  }
}

std::error_code SerialDeviceEmulator::run(const std::atomic<bool>& stop) {
  std::array<std::uint8_t, 4096> buf{};
  while (!stop.load(std::memory_order_relaxed)) {
    const std::int64_t now = clock_.now_ns();
    if (faults_.unplug && !unplug_done_ && tracking_seconds(now) >= faults_.unplug->period_s) {
      unplug_done_ = true;
      ++unplugs_;
      pty_.close();  // the host's reads now fail with EIO, its port path is gone
      const std::int64_t replug = now + static_cast<std::int64_t>(faults_.unplug->duration_s * hal::kNsPerS);
      while (clock_.now_ns() < replug && !stop.load(std::memory_order_relaxed)) clock_.sleep_for_ns(10 * hal::kNsPerMs);
      if (stop.load(std::memory_order_relaxed)) break;
      on_power_cycle();
      if (auto ec = pty_.open(link_)) return ec;
      continue;
    }
    if (break_pending_.exchange(false)) on_break();
    if (const int rts = rts_level_.load(); rts != rts_seen_) {
      rts_seen_ = rts;
      on_rts(rts != 0);
    }
    const auto r = pty_.read(buf, std::chrono::milliseconds(2));
    if (r.bytes > 0) {
      if (pty_.host_baud() == device_baud()) {
        on_bytes({buf.data(), r.bytes});
      } else {
        on_noise();
      }
    }
    on_tick(clock_.now_ns());
  }
  return {};
}

}  // namespace lapnav::sim
