#include "lapnav/hal/video_device.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>

namespace lapnav::hal {

std::error_code LinuxVideoDevice::open(const char* path) {
  close();
  // Non-blocking: DQBUF answers EAGAIN and poll() does the waiting, with a timeout.
  fd_ = ::open(path, O_RDWR | O_NONBLOCK | O_CLOEXEC);
  return fd_ < 0 ? errno_code(errno) : std::error_code();
}

std::error_code LinuxVideoDevice::ioctl(unsigned long request, void* arg) {
  if (fd_ < 0) return errno_code(EBADF);
  int r;
  do {
    r = ::ioctl(fd_, request, arg);
  } while (r < 0 && errno == EINTR);
  return r < 0 ? errno_code(errno) : std::error_code();
}

void* LinuxVideoDevice::mmap(std::size_t length, std::int64_t offset) {
  if (fd_ < 0) return nullptr;
  void* p = ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, static_cast<off_t>(offset));
  return p == MAP_FAILED ? nullptr : p;
}

std::error_code LinuxVideoDevice::munmap(void* addr, std::size_t length) {
  return ::munmap(addr, length) < 0 ? errno_code(errno) : std::error_code();
}

std::error_code LinuxVideoDevice::poll(int timeout_ms) {
  if (fd_ < 0) return errno_code(EBADF);
  pollfd p{fd_, POLLIN, 0};
  int r;
  do {
    r = ::poll(&p, 1, timeout_ms);
  } while (r < 0 && errno == EINTR);
  if (r < 0) return errno_code(errno);
  if (r == 0) return errno_code(ETIMEDOUT);
  if (p.revents & POLLHUP) return errno_code(ENODEV);  // unplugged
  if (p.revents & POLLNVAL) return errno_code(EBADF);
  if (p.revents & POLLERR) return errno_code(EINVAL);  // V4L2: not streaming, or no buffer queued
  return {};
}

void LinuxVideoDevice::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

}  // namespace lapnav::hal
