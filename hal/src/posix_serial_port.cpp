#include "lapnav/hal/posix_serial_port.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>

#include "lapnav/hal/poll_readable.hpp"

namespace lapnav::hal {
namespace {

std::error_code last_error() { return {errno, std::system_category()}; }

}  // namespace

bool is_supported_baud(int baud) {
  // What the trackers use (docs/protocols.md §1.6, §2.1); anything else is a config error.
  constexpr std::array kRates{2400, 4800, 9600, 14400, 19200, 38400, 57600, 115200, 230400, 460800, 921600, 1228739};
  return std::find(kRates.begin(), kRates.end(), baud) != kRates.end();
}

std::error_code PosixSerialPort::open(const SerialSettings& settings) {
  close();
  const int fd = ::open(path_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return last_error();
  // Exclusive use: a second lapnav (or a stray terminal program) must not share the line.
  if (flock(fd, LOCK_EX | LOCK_NB) != 0 || ioctl(fd, TIOCEXCL) != 0) {
    const auto ec = errno == EWOULDBLOCK ? std::make_error_code(std::errc::device_or_resource_busy) : last_error();
    ::close(fd);
    return ec;
  }
  fd_ = fd;
  if (auto ec = configure(settings)) {
    close();
    return ec;
  }
  return flush_input();
}

void PosixSerialPort::close() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

std::error_code PosixSerialPort::configure(const SerialSettings& settings) {
  if (!is_supported_baud(settings.baud)) return std::make_error_code(std::errc::invalid_argument);
  termios tio{};
  if (tcgetattr(fd_, &tio) != 0) return last_error();
  cfmakeraw(&tio);  // 8 data bits, no parity, no echo, no translation
  tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS);
  tio.c_cflag |= CLOCAL | CREAD | CS8;
  if (settings.hardware_flow_control) tio.c_cflag |= CRTSCTS;
  tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  if (tcsetattr(fd_, TCSANOW, &tio) != 0) return last_error();
  if (auto ec = set_termios_baud(fd_, settings.baud)) return ec;
  settings_ = settings;
  return {};
}

IoResult PosixSerialPort::write(std::span<const std::uint8_t> bytes) {
  const IoResult r = write_all(bytes);
  if (r.bytes > 0) clock_.notify_event();  // the device end may be waiting on the clock for them
  return r;
}

IoResult PosixSerialPort::write_all(std::span<const std::uint8_t> bytes) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno == EAGAIN) {
      pollfd p{fd_, POLLOUT, 0};
      if (poll(&p, 1, 1000) <= 0 || (p.revents & (POLLERR | POLLHUP)))
        return {done, std::make_error_code(std::errc::io_error)};
      continue;
    }
    return {done, last_error()};
  }
  return {done, {}};
}

IoResult PosixSerialPort::read(std::span<std::uint8_t> out, std::chrono::milliseconds timeout) {
  if (fd_ < 0) return {0, std::make_error_code(std::errc::bad_file_descriptor)};
  pollfd p{fd_, POLLIN, 0};
  const int rc = poll_readable(p, timeout, clock_);
  if (rc < 0) return {0, last_error()};
  if (rc == 0) return {0, {}};
  if ((p.revents & POLLIN) == 0) return {0, std::make_error_code(std::errc::io_error)};  // hung up
  const ssize_t n = ::read(fd_, out.data(), out.size());
  if (n > 0) return {static_cast<std::size_t>(n), {}};
  if (n < 0 && (errno == EAGAIN || errno == EINTR)) return {0, {}};
  return {0, n == 0 ? std::make_error_code(std::errc::io_error) : last_error()};
}

std::error_code PosixSerialPort::flush_input() {
  return tcflush(fd_, TCIFLUSH) == 0 ? std::error_code{} : last_error();
}

std::error_code PosixSerialPort::send_break() { return tcsendbreak(fd_, 0) == 0 ? std::error_code{} : last_error(); }

std::error_code PosixSerialPort::set_rts(bool asserted) {
  int bit = TIOCM_RTS;
  return ioctl(fd_, asserted ? TIOCMBIS : TIOCMBIC, &bit) == 0 ? std::error_code{} : last_error();
}

}  // namespace lapnav::hal
