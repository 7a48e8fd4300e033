#include "lapnav/igtl/wall_clock.hpp"

#include <time.h>

namespace lapnav::igtl {

WallClockMap::WallClockMap(const hal::Clock& clock) {
  // CLOCK_REALTIME between two readings of the unit's clock: the pair closest together gives
  // the offset, so a preemption between the readings does not enter it.
  std::int64_t best_gap = INT64_MAX;
  for (int k = 0; k < 5; ++k) {
    const std::int64_t before = clock.now_ns();
    timespec ts{};
    clock_gettime(CLOCK_REALTIME, &ts);
    const std::int64_t after = clock.now_ns();
    if (after - before < best_gap) {
      best_gap = after - before;
      offset_ns_ = (ts.tv_sec * hal::kNsPerS + ts.tv_nsec) - (before + (after - before) / 2);
    }
  }
}

}  // namespace lapnav::igtl
