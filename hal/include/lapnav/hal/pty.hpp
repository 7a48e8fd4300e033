#pragma once
// The device end of a pseudo-terminal: what a simulated tracker (or a replayed capture)
// holds. The host side opens slave_path() with PosixSerialPort exactly like /dev/ttyUSB0.
// Note: a Linux pty carries no serial break and no modem lines; tcsendbreak() on the slave
// succeeds without effect and TIOCMBIS fails, so emulators cannot observe either.
#include <chrono>
#include <optional>
#include <string>

#include "lapnav/hal/clock.hpp"
#include "lapnav/hal/serial_port.hpp"

namespace lapnav::hal {

class PtyDevice {
 public:
  // Reads wait on `clock`; a write or a close is an event on it (hal::Clock::notify_event).
  explicit PtyDevice(const Clock& clock = monotonic_clock()) : clock_(clock) {}
  ~PtyDevice() { close(); }
  PtyDevice(const PtyDevice&) = delete;
  PtyDevice& operator=(const PtyDevice&) = delete;

  // Creates a pty pair in raw mode. With `link`, a symlink at that path points at the slave
  // (replacing an old link), so hosts can be configured with a stable name.
  std::error_code open(const std::optional<std::string>& link = std::nullopt);
  // Cable pull: the host's reads fail with EIO, the slave and the link disappear.
  void close();
  bool is_open() const { return master_ >= 0; }

  const std::string& slave_path() const { return slave_path_; }
  // Waits up to `timeout` of the clock's time for bytes from the host.
  IoResult read(std::span<std::uint8_t> out, std::chrono::milliseconds timeout);
  IoResult write(std::span<const std::uint8_t> bytes);
  // The baud rate the host last programmed on its end (a pty passes bytes at any rate, so
  // an emulator compares this with its own rate to model a mismatch).
  int host_baud() const;

 private:
  IoResult write_all(std::span<const std::uint8_t> bytes);
  const Clock& clock_;
  int master_ = -1;
  int slave_keeper_ = -1;  // keeps the slave open so the master never sees a hang-up
  std::string slave_path_;
  std::optional<std::string> link_;
};

}  // namespace lapnav::hal
