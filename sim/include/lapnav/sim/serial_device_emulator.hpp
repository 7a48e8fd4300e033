#pragma once
// What every simulated serial device shares: the pty it sits on, the baud-rate model (a
// host at the wrong rate sends and receives garbage), fault randomness, and the cable pull
// (pty closed, re-created after a while, device power-cycled).
#include <atomic>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "lapnav/hal/clock.hpp"
#include "lapnav/hal/pty.hpp"
#include "lapnav/sim/faults.hpp"

namespace lapnav::sim {

class SerialDeviceEmulator {
 public:
  SerialDeviceEmulator(const hal::Clock& clock, FaultSpec faults, std::uint64_t seed, std::optional<std::string> link);
  virtual ~SerialDeviceEmulator() = default;

  std::error_code open();
  // The path a host opens: the link when one was asked for, else the pty slave.
  const std::string& port_path() const { return link_ ? *link_ : pty_.slave_path(); }
  const std::string& slave_path() const { return pty_.slave_path(); }
  // CLOCK_MONOTONIC when the last write to the host was issued (for latency measurements).
  std::int64_t last_write_ns() const { return last_write_ns_.load(std::memory_order_acquire); }
  // Serves the host until `stop` is set. Returns early only if the pty cannot be re-created.
  std::error_code run(const std::atomic<bool>& stop);
  std::uint64_t unplugs() const { return unplugs_.load(); }
  // A serial break on the line, which a pty cannot carry: tests call this where a real port
  // would have sent one. Thread-safe; handled by run() on the device's thread.
  void serial_break() {
    break_pending_.store(true);
    clock_.notify_event();
  }
  // The RTS line, likewise (a bird is held in reset while RTS is high).
  void set_rts(bool asserted) {
    rts_level_.store(asserted ? 1 : 0);
    clock_.notify_event();
  }

 protected:
  virtual void on_bytes(std::span<const std::uint8_t> bytes) = 0;
  virtual void on_tick(std::int64_t now_ns) = 0;
  virtual void on_power_cycle() = 0;
  // Bytes sent at a rate other than the device's arrive as framing errors.
  virtual void on_noise() {}
  virtual void on_break() {}
  virtual void on_rts(bool /*asserted*/) {}
  virtual int device_baud() const = 0;

  void send(std::span<const std::uint8_t> bytes);
  void send(std::string_view text) { send({reinterpret_cast<const std::uint8_t*>(text.data()), text.size()}); }
  bool chance(double p);
  std::uint64_t random_u64();
  // Marks the moment faults scheduled "after tracking starts" count from.
  void tracking_started(std::int64_t now_ns);
  double tracking_seconds(std::int64_t now_ns) const;

  const hal::Clock& clock_;
  FaultSpec faults_;

 private:
  hal::PtyDevice pty_;
  std::optional<std::string> link_;
  std::uint64_t seed_;
  std::uint64_t draws_ = 0;
  std::int64_t tracking_start_ns_ = -1;
  bool unplug_done_ = false;
  std::atomic<std::uint64_t> unplugs_{0};
  std::atomic<bool> break_pending_{false};
  std::atomic<int> rts_level_{0};
  int rts_seen_ = 0;
  std::atomic<std::int64_t> last_write_ns_{0};
};

}  // namespace lapnav::sim
