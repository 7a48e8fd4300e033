// One sample through the filter into the pose history (core/time/tool_tracking.hpp), as the
// unit's tracker thread and `lapnav filter` both do it: what each kind of sample leaves behind.
#include <gtest/gtest.h>

#include "lapnav/core/time/tool_tracking.hpp"

namespace lapnav::core {
namespace {

constexpr std::int64_t kMs = 1'000'000;

ToolSample still(std::int64_t t_ns, double x_mm = 10.0) {
  ToolSample s;
  s.set_tool_name("0A");
  s.t_sample_ns = s.t_receive_ns = t_ns;
  s.status = ToolStatus::ok;
  s.has_position = s.has_orientation = true;
  s.position_mm = {x_mm, -20.0, -150.0};
  return s;
}

class ToolTracking : public ::testing::Test {
 protected:
  TrackingUpdate feed(const ToolSample& s) {
    const TrackingUpdate u = filter_sample(filter_, s);
    recorded_ = record(history_, u);
    return u;
  }
  PoseFilter filter_;
  PoseHistory history_{64, 100 * kMs};
  bool recorded_ = false;
};

TEST_F(ToolTracking, AcceptedSamplesLeaveTheFiltersStatesInTheHistory) {
  for (int i = 0; i < 20; ++i) {
    const TrackingUpdate u = feed(still(i * 25 * kMs));
    EXPECT_TRUE(u.has_state && recorded_) << i;
    EXPECT_EQ(u.state.t_ns, i * 25 * kMs);
  }
  const PoseAnswer a = history_.at(19 * 25 * kMs);
  ASSERT_TRUE(a.ok());
  EXPECT_NEAR((a.pose.T_field_sensor.translation_mm - Eigen::Vector3d(10, -20, -150)).norm(), 0, 1e-6);
}

TEST_F(ToolTracking, AToolOutOfVolumeLeavesAMarkThatSaysSo) {
  for (int i = 0; i < 10; ++i) feed(still(i * 25 * kMs));
  ToolSample out = still(10 * 25 * kMs);
  out.status = ToolStatus::out_of_volume;
  out.has_position = out.has_orientation = false;
  const TrackingUpdate u = feed(out);
  EXPECT_EQ(u.outcome, UpdateOutcome::no_pose);
  EXPECT_TRUE(recorded_);
  const PoseAnswer a = history_.at(10 * 25 * kMs + kMs);
  EXPECT_EQ(a.reason, NoPose::tool_missing);
  EXPECT_TRUE(a.pose.flags & kPoseOutOfVolume);
  ToolSample missing = still(11 * 25 * kMs);
  missing.status = ToolStatus::missing;
  missing.has_position = missing.has_orientation = false;
  feed(missing);
  const PoseAnswer b = history_.at(11 * 25 * kMs + kMs);
  EXPECT_EQ(b.reason, NoPose::tool_missing);
  EXPECT_FALSE(b.pose.flags & kPoseOutOfVolume);
}

TEST_F(ToolTracking, AGatedSpikeLeavesThePredictionFlaggedRejected) {
  for (int i = 0; i < 40; ++i) feed(still(i * 25 * kMs));
  const TrackingUpdate u = feed(still(40 * 25 * kMs, 60.0));  // 50 mm off a still tool
  ASSERT_EQ(u.outcome, UpdateOutcome::rejected_gate);
  EXPECT_TRUE(recorded_);
  const PoseAnswer a = history_.at(40 * 25 * kMs);
  ASSERT_TRUE(a.ok());
  EXPECT_TRUE(a.pose.flags & kPoseRejected);
  EXPECT_NEAR(a.pose.T_field_sensor.translation_mm.x(), 10.0, 0.5);
}

TEST_F(ToolTracking, OutOfOrderDuplicateAndInvalidSamplesLeaveTheHistoryAsItWas) {
  for (int i = 0; i < 10; ++i) feed(still(i * 25 * kMs));
  const std::size_t size = history_.size();
  EXPECT_EQ(feed(still(5 * 25 * kMs)).outcome, UpdateOutcome::out_of_order);
  EXPECT_FALSE(recorded_);
  EXPECT_EQ(feed(still(9 * 25 * kMs)).outcome, UpdateOutcome::duplicate);
  EXPECT_FALSE(recorded_);
  ToolSample nan = still(10 * 25 * kMs);
  nan.position_mm.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(feed(nan).outcome, UpdateOutcome::invalid);
  EXPECT_FALSE(recorded_);
  EXPECT_EQ(history_.size(), size);
}

}  // namespace
}  // namespace lapnav::core
