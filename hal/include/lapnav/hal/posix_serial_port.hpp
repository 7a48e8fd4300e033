#pragma once
#include "lapnav/hal/clock.hpp"
#include "lapnav/hal/serial_port.hpp"

namespace lapnav::hal {

// termios serial port on a device node (/dev/ttyUSB0, a pty slave, a symlink to either).
// Raw mode, 8N1, VMIN=0/VTIME=0 with poll() for timeouts, on `clock`'s time. Exclusive: flock + TIOCEXCL.
class PosixSerialPort final : public SerialPort {
 public:
  explicit PosixSerialPort(std::string path, const Clock& clock = monotonic_clock())
      : path_(std::move(path)), clock_(clock) {}
  ~PosixSerialPort() override { close(); }
  PosixSerialPort(const PosixSerialPort&) = delete;
  PosixSerialPort& operator=(const PosixSerialPort&) = delete;

  std::error_code open(const SerialSettings& settings) override;
  void close() override;
  bool is_open() const override { return fd_ >= 0; }
  std::error_code configure(const SerialSettings& settings) override;
  const SerialSettings& settings() const override { return settings_; }
  IoResult write(std::span<const std::uint8_t> bytes) override;
  IoResult read(std::span<std::uint8_t> out, std::chrono::milliseconds timeout) override;
  std::error_code flush_input() override;
  std::error_code send_break() override;
  std::error_code set_rts(bool asserted) override;
  const std::string& path() const override { return path_; }

 private:
  IoResult write_all(std::span<const std::uint8_t> bytes);
  std::string path_;
  const Clock& clock_;
  int fd_ = -1;
  SerialSettings settings_;
};

// Programs `baud` on an open tty fd (both directions); BOTHER for non-standard rates.
std::error_code set_termios_baud(int fd, int baud);
// The baud rate currently programmed on a tty fd (for a pty master: its slave's).
int get_termios_baud(int fd);

}  // namespace lapnav::hal
