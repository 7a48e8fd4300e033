#pragma once
// The V4L2 system-call seam (docs/architecture.md "Layers"): a capture driver talks to a video
// device only through these calls, with the kernel's own structs and request codes
// (<linux/videodev2.h>). LinuxVideoDevice passes them to the kernel; sim::SimCaptureCard
// implements the same semantics in user space, so the driver is identical on both.
// Errors come back as std::error_code (errno's values, system category), as from the rest of
// hal; poll's "nothing within the time" is std::errc::timed_out.
#include <cstddef>
#include <cstdint>
#include <system_error>

namespace lapnav::hal {

// An errno value as the seam's error.
inline std::error_code errno_code(int e) { return {e, std::system_category()}; }

class VideoDevice {
 public:
  virtual ~VideoDevice() = default;
  virtual std::error_code open(const char* path) = 0;
  virtual std::error_code ioctl(unsigned long request, void* arg) = 0;
  virtual void* mmap(std::size_t length, std::int64_t offset) = 0;  // nullptr on failure
  virtual std::error_code munmap(void* addr, std::size_t length) = 0;
  // Waits for a filled buffer: success when one is ready to dequeue, timed_out when none came
  // in time, or the device's error (ENODEV: gone; EINVAL: not streaming or nothing queued,
  // V4L2's POLLERR).
  virtual std::error_code poll(int timeout_ms) = 0;
  virtual void close() = 0;
  virtual bool is_open() const = 0;
};

class LinuxVideoDevice final : public VideoDevice {
 public:
  ~LinuxVideoDevice() override { close(); }
  std::error_code open(const char* path) override;
  std::error_code ioctl(unsigned long request, void* arg) override;
  void* mmap(std::size_t length, std::int64_t offset) override;
  std::error_code munmap(void* addr, std::size_t length) override;
  std::error_code poll(int timeout_ms) override;
  void close() override;
  bool is_open() const override { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

}  // namespace lapnav::hal
