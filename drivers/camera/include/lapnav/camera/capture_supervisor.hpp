#pragma once
// Keeps a capture running, whichever backend delivers it: on device loss (ENODEV/EIO) it closes, and reopens and
// reconfigures with exponential back-off while the caller's loop goes on (docs/architecture.md "Safety
// rules). next() never blocks longer than its timeout or one reconnect attempt.
#include <optional>

#include "lapnav/camera/frame_source.hpp"
#include "lapnav/core/time/backoff.hpp"
#include "lapnav/hal/clock.hpp"

namespace lapnav::camera {

class CaptureSupervisor {
 public:
  CaptureSupervisor(FrameSource& capture, const hal::Clock& clock, CaptureRequest request,
                    std::int64_t initial_backoff_ns = 100 * hal::kNsPerMs,
                    std::int64_t max_backoff_ns = 5 * hal::kNsPerS)
      : capture_(capture), clock_(clock), request_(request), backoff_{initial_backoff_ns, max_backoff_ns} {}

  // First connection: errors are returned as they are (one clear sentence for the user).
  core::Result<Negotiated> connect();
  // A frame, or nullopt (timeout, device lost, reconnecting); last_error() says which.
  std::optional<Frame> next(int timeout_ms);
  core::Status release(const Frame& f) { return capture_.release(f); }
  bool reconnecting() const { return reconnecting_; }
  const std::optional<core::Error>& last_error() const { return last_error_; }
  const CaptureCounters& counters() const { return capture_.counters(); }

 private:
  FrameSource& capture_;
  const hal::Clock& clock_;
  CaptureRequest request_;
  core::Backoff backoff_;
  bool reconnecting_ = false;
  std::optional<core::Error> last_error_;
};

}  // namespace lapnav::camera
