#pragma once
// When to poll a tracker next (the latency of docs/performance.md). On a fixed period, which for the Aurora is
// 9 % shorter than its frame so that the polls sweep every phase of it (aurora_tracker.hpp).
// Then about one poll in eleven falls in the frame the poll before it read, and its reply
// repeats that frame. The next frame begins at most one frame less one period after that
// poll began; waiting a whole period instead would read it 45 ms after the last new sample.
// So a poll that saw its frame again is repeated as soon as the next frame can have begun,
// and the period counts on from the repeat. On a line fast enough that the reply is in before
// then (921600 baud: 1 ms), the next poll falls again just before a frame begins: the polls
// settle at two a frame, and each frame is read within the repeat delay of its start
// (test_poll_schedule: 2.7 ms at worst, against 17.5 ms with the 9 ms replies of 115200 baud).
#include <algorithm>
#include <cstdint>
#include <optional>

namespace lapnav::emtracker {

class PollSchedule {
 public:
  PollSchedule() = default;
  // repeat_after_ns: how long after a poll that saw its frame again the next frame has surely begun.
  PollSchedule(std::int64_t period_ns, std::int64_t repeat_after_ns)
      : period_ns_(period_ns), repeat_after_ns_(repeat_after_ns) {}

  std::int64_t period_ns() const { return period_ns_; }
  std::int64_t repeat_after_ns() const { return repeat_after_ns_; }

  // The poll that began at started_ns has returned at now_ns; repeated: its reply held no new
  // frame. Returns when to poll next: never before now (no burst to catch up after a slow
  // reply or a reconnect).
  std::int64_t after_poll(std::int64_t started_ns, bool repeated, std::int64_t now_ns) {
    const std::int64_t planned = planned_ns_.value_or(started_ns);  // when this poll was due
    planned_ns_ = std::max(repeated ? started_ns + repeat_after_ns_ : planned + period_ns_, now_ns);
    return *planned_ns_;
  }

 private:
  std::int64_t period_ns_ = 0, repeat_after_ns_ = 0;
  std::optional<std::int64_t> planned_ns_;  // when the next poll is due
};

}  // namespace lapnav::emtracker
