#pragma once
// A serial line as the drivers see it: 8N1, a baud rate, optional RTS/CTS flow control,
// break, modem-line control, poll-based reads with a timeout. Implemented over termios
// (PosixSerialPort); the simulator's devices sit on the other end of a real pty.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <system_error>

namespace lapnav::hal {

struct SerialSettings {
  int baud = 9600;
  bool hardware_flow_control = false;  // RTS/CTS
};

// Baud rates the termios layer can program (standard Bxxx codes, or BOTHER for the others).
bool is_supported_baud(int baud);

struct IoResult {
  std::size_t bytes = 0;
  std::error_code error;  // empty on success; a timeout is success with bytes == 0
};

class SerialPort {
 public:
  virtual ~SerialPort() = default;

  // Opens the port with the given settings, exclusively (a second opener gets EBUSY).
  virtual std::error_code open(const SerialSettings& settings) = 0;
  virtual void close() = 0;
  virtual bool is_open() const = 0;
  virtual std::error_code configure(const SerialSettings& settings) = 0;
  virtual const SerialSettings& settings() const = 0;

  virtual IoResult write(std::span<const std::uint8_t> bytes) = 0;
  // Waits up to `timeout` for at least one byte, then returns what is available (at most
  // out.size()). A hung-up line (device gone) is an error (EIO), never a silent 0.
  virtual IoResult read(std::span<std::uint8_t> out, std::chrono::milliseconds timeout) = 0;
  virtual std::error_code flush_input() = 0;
  virtual std::error_code send_break() = 0;
  // RTS line: ENOTTY/EINVAL where the line has no modem control (ptys, 3-wire cables).
  virtual std::error_code set_rts(bool asserted) = 0;

  virtual const std::string& path() const = 0;
};

}  // namespace lapnav::hal
