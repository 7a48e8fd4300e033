#pragma once
// The wall-clock time an OpenIGTLink message carries for a time on the unit's clock (hal::Clock:
// CLOCK_MONOTONIC, or a lockstep clock's): one offset, read once when the server starts, so that
// the times a client sees keep the unit's own spacing and never step when NTP sets the wall clock.
#include <cstdint>

#include "lapnav/hal/clock.hpp"

namespace lapnav::igtl {

class WallClockMap {
 public:
  explicit WallClockMap(const hal::Clock& clock);
  std::int64_t wall_ns(std::int64_t t_ns) const { return t_ns + offset_ns_; }

 private:
  std::int64_t offset_ns_ = 0;
};

}  // namespace lapnav::igtl
