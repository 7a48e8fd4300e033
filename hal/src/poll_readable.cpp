#include "lapnav/hal/poll_readable.hpp"

#include <cerrno>

namespace lapnav::hal {

int poll_readable(pollfd& p, std::chrono::milliseconds timeout, const Clock& clock) {
  int rc = 0;
  const auto poll_once = [&](int timeout_ms) {
    do {
      rc = ::poll(&p, 1, timeout_ms);
    } while (rc < 0 && errno == EINTR);
    return rc != 0;
  };
  const std::int64_t deadline = clock.now_ns() + static_cast<std::int64_t>(timeout.count()) * kNsPerMs;
  wait_until(
      clock, deadline, [&] { return poll_once(0); },
      [&](std::int64_t) { return poll_once(static_cast<int>(timeout.count())); });
  return rc;
}

}  // namespace lapnav::hal
