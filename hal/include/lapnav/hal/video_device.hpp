#pragma once
// The V4L2 system-call seam (docs/architecture.md "Layers"): a capture driver talks to a video
// device only through these calls, with the kernel's own structs and request codes
// (<linux/videodev2.h>). LinuxVideoDevice passes them to the kernel; sim::SimCaptureCard
// implements the same semantics in user space, so the driver is identical on both.
// Errors come back as -errno, not through the global errno.
#include <cstddef>
#include <cstdint>

namespace lapnav::hal {

class VideoDevice {
 public:
  virtual ~VideoDevice() = default;
  virtual int open(const char* path) = 0;                           // 0 or -errno
  virtual int ioctl(unsigned long request, void* arg) = 0;          // 0 or -errno
  virtual void* mmap(std::size_t length, std::int64_t offset) = 0;  // nullptr on failure
  virtual int munmap(void* addr, std::size_t length) = 0;           // 0 or -errno
  // Waits for a filled buffer: 1 ready to dequeue, 0 timeout, -errno (ENODEV: device gone;
  // EINVAL: not streaming or nothing queued, V4L2's POLLERR).
  virtual int poll(int timeout_ms) = 0;
  virtual void close() = 0;
  virtual bool is_open() const = 0;
};

class LinuxVideoDevice final : public VideoDevice {
 public:
  ~LinuxVideoDevice() override { close(); }
  int open(const char* path) override;
  int ioctl(unsigned long request, void* arg) override;
  void* mmap(std::size_t length, std::int64_t offset) override;
  int munmap(void* addr, std::size_t length) override;
  int poll(int timeout_ms) override;
  void close() override;
  bool is_open() const override { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

}  // namespace lapnav::hal
