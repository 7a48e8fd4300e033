// The tracker poll schedule (poll_schedule.hpp): on its period, a repeat polled again as soon
// as the next frame can have begun, never a burst to catch up.
#include <gtest/gtest.h>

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
