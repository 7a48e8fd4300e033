#include "lapnav/hal/pty.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>

#include "lapnav/hal/poll_readable.hpp"
#include "lapnav/hal/posix_serial_port.hpp"

namespace lapnav::hal {
namespace {
std::error_code last_error() { return {errno, std::system_category()}; }
}  // namespace

std::error_code PtyDevice::open(const std::optional<std::string>& link) {
  close();
  master_ = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (master_ < 0) return last_error();
  char name[128];
  if (grantpt(master_) != 0 || unlockpt(master_) != 0 || ptsname_r(master_, name, sizeof name) != 0) {
    const auto ec = last_error();
    close();
    return ec;
  }
  slave_path_ = name;
  slave_keeper_ = ::open(name, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (slave_keeper_ < 0) {
    const auto ec = last_error();
    close();
    return ec;
  }
  // Raw from the start: with the default ECHO the line discipline would echo the device's
  // own replies back to it before the host has configured the port.
  termios tio{};
  tcgetattr(slave_keeper_, &tio);
  cfmakeraw(&tio);
  tcsetattr(slave_keeper_, TCSANOW, &tio);
  set_termios_baud(slave_keeper_, 9600);
  if (link) {
    ::unlink(link->c_str());
    if (::symlink(name, link->c_str()) != 0) {
      const auto ec = last_error();
      close();
      return ec;
    }
    link_ = link;
  }
  return {};
}

void PtyDevice::close() {
  if (link_) {
    ::unlink(link_->c_str());
    link_.reset();
  }
  const bool was_open = master_ >= 0;
  if (slave_keeper_ >= 0) ::close(slave_keeper_);
  if (master_ >= 0) ::close(master_);
  slave_keeper_ = master_ = -1;
  if (was_open) clock_.notify_event();  // the host's waiting read now fails
}

IoResult PtyDevice::read(std::span<std::uint8_t> out, std::chrono::milliseconds timeout) {
  pollfd p{master_, POLLIN, 0};
  const int rc = poll_readable(p, timeout, clock_);
  if (rc <= 0) return {0, rc < 0 ? last_error() : std::error_code{}};
  const ssize_t n = ::read(master_, out.data(), out.size());
  if (n > 0) return {static_cast<std::size_t>(n), {}};
  if (n < 0 && (errno == EAGAIN || errno == EINTR)) return {0, {}};
  return {0, n == 0 ? std::make_error_code(std::errc::io_error) : last_error()};
}

IoResult PtyDevice::write(std::span<const std::uint8_t> bytes) {
  const IoResult r = write_all(bytes);
  if (r.bytes > 0) clock_.notify_event();  // the host may be waiting on the clock for them
  return r;
}

IoResult PtyDevice::write_all(std::span<const std::uint8_t> bytes) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(master_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
    } else if (n < 0 && errno == EAGAIN) {
      pollfd p{master_, POLLOUT, 0};
      if (poll(&p, 1, 200) <= 0) return {done, std::make_error_code(std::errc::timed_out)};
    } else if (!(n < 0 && errno == EINTR)) {
      return {done, last_error()};
    }
  }
  return {done, {}};
}

int PtyDevice::host_baud() const { return get_termios_baud(slave_keeper_); }

}  // namespace lapnav::hal
