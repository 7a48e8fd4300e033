// The tracker poll schedule (poll_schedule.hpp): on its period, a repeat polled again as soon
// as the next frame can have begun, never a burst to catch up.
#include <gtest/gtest.h>

#include <algorithm>

#include "lapnav/emtracker/poll_schedule.hpp"

using lapnav::emtracker::PollSchedule;

namespace {
constexpr std::int64_t kPeriod = 22'750'000, kRepeatAfter = 2'250'000, kReply = 10'000'000;
}

TEST(PollSchedule, KeepsItsPeriodFromTheFirstPollWhateverEachReplyTakes) {
  PollSchedule s(kPeriod, kRepeatAfter);
  std::int64_t started = 1'000'000'000;
  for (int k = 1; k <= 20; ++k) {
    const std::int64_t next = s.after_poll(started, false, started + kReply + k * 100'000);  // replies that vary
    EXPECT_EQ(next, 1'000'000'000 + k * kPeriod);
    started = next + 300'000;  // each wake-up a little late: the grid does not slip
  }
}

TEST(PollSchedule, ARepeatIsPolledAgainOnceTheNextFrameHasBegunAndThePeriodCountsFromThere) {
  PollSchedule s(kPeriod, kRepeatAfter);
  const std::int64_t t0 = 0;
  // A reply slower than the repeat delay: poll again the moment it is in.
  EXPECT_EQ(s.after_poll(t0, true, t0 + kReply), t0 + kReply);
  EXPECT_EQ(s.after_poll(t0 + kReply, false, t0 + 2 * kReply), t0 + kReply + kPeriod);
  // A fast reply (a high baud rate): wait until the next frame must have begun.
  const std::int64_t t1 = t0 + kReply + kPeriod;
  EXPECT_EQ(s.after_poll(t1, true, t1 + 1'000'000), t1 + kRepeatAfter);
  EXPECT_EQ(s.after_poll(t1 + kRepeatAfter, false, t1 + kRepeatAfter + 1'000'000), t1 + kRepeatAfter + kPeriod);
}

TEST(PollSchedule, AfterALongStallItPollsOnceAtOnceNotInABurst) {
  PollSchedule s(kPeriod, kRepeatAfter);
  EXPECT_EQ(s.after_poll(0, false, kReply), kPeriod);
  const std::int64_t stalled = 2'000'000'000;  // a reconnect that took two seconds
  EXPECT_EQ(s.after_poll(kPeriod, false, stalled), stalled);
  EXPECT_EQ(s.after_poll(stalled, false, stalled + kReply), stalled + kPeriod);
}

// A modelled Aurora: frame n begins at kFirstFrame + n frames; a poll reads the newest frame
// begun when it reaches the device, and its reply is in `reply_ns` after the poll began. A new
// frame's age is taken when its reply is in, after the first second.
struct PolledFrames {
  double mean_age_ms = 0, worst_age_ms = 0;
  double polls_per_frame = 0;  // over the whole run
};

PolledFrames poll_for_ten_seconds(std::int64_t reply_ns) {
  constexpr std::int64_t kFrame = 25'000'000, kFirstFrame = 7'300'000, kToDevice = 100'000;
  PolledFrames out;
  PollSchedule s(kPeriod, kRepeatAfter);
  std::int64_t t = 0, last_frame = -1, polls = 0, frames = 0, aged = 0;
  double age_sum_ms = 0;
  while (t < 10'000'000'000) {
    const std::int64_t frame = (t + kToDevice - kFirstFrame) / kFrame;
    const bool repeated = frame == last_frame;
    if (!repeated) {
      ++frames;
      if (t > 1'000'000'000) {
        const double age_ms = static_cast<double>(t + reply_ns - (kFirstFrame + frame * kFrame)) / 1e6;
        out.worst_age_ms = std::max(out.worst_age_ms, age_ms);
        age_sum_ms += age_ms, ++aged;
      }
    }
    last_frame = frame;
    ++polls;
    t = s.after_poll(t, repeated, t + reply_ns);
  }
  out.mean_age_ms = age_sum_ms / static_cast<double>(aged);
  out.polls_per_frame = static_cast<double>(polls) / static_cast<double>(frames);
  return out;
}

TEST(PollSchedule, OnAFastLineEachFrameIsReadWithinTheRepeatDelayOfItsStart) {
  // 921600 baud (a BX reply for two tools in about 1 ms): once a poll has repeated its frame,
  // the period counted from the repeat lands every later poll just before a frame begins and
  // its repeat just after: two polls a frame, each frame read fresh.
  const PolledFrames fast = poll_for_ten_seconds(1'000'000);
  EXPECT_LE(fast.worst_age_ms, (kRepeatAfter + 1'000'000) / 1e6);  // measured 2.7 ms
  EXPECT_NEAR(fast.polls_per_frame, 2.0, 0.05);
  // 115200 baud (8 ms on the wire, 9 with the device's turnaround): a repeat is polled again
  // only once its reply is in, the phase keeps sweeping, and the frames arrive older.
  const PolledFrames slow = poll_for_ten_seconds(9'000'000);
  EXPECT_GT(slow.mean_age_ms, 4 * fast.mean_age_ms);  // measured 12.7 ms against 2.4
  EXPECT_GT(slow.worst_age_ms, 15.0);                 // measured 17.5 ms
  EXPECT_LT(slow.polls_per_frame, 1.3);               // measured 1.25
}
