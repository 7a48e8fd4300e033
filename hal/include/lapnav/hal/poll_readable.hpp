#pragma once
// poll(2) for input on one descriptor, for a timeout on a given clock (a stepped clock's time,
// clock.hpp, or the kernel's).
#include <poll.h>

#include <chrono>

#include "lapnav/hal/clock.hpp"

namespace lapnav::hal {

// poll's result for `p` (events POLLIN), EINTR retried: >0 ready, 0 timed out, <0 errno.
int poll_readable(pollfd& p, std::chrono::milliseconds timeout, const Clock& clock);

}  // namespace lapnav::hal
