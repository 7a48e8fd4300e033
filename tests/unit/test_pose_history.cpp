// PoseHistory: interpolation between filtered states, prediction to the horizon, "no pose"
// with its reason, against a trajectory whose states are known exactly.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/core/time/pose_history.hpp"
#include "lapnav/sim/sample_stream.hpp"

namespace lapnav::core {
namespace {

constexpr std::int64_t kMs = 1'000'000;

// A state of uniform motion: 100 mm/s along x, 1 rad/s about z.
FilteredPose uniform_state(std::int64_t t) {
  const double ts = static_cast<double>(t) * 1e-9;
  FilteredPose s;
  s.t_ns = t;
  s.has_position = s.has_orientation = true;
  s.T_field_sensor = {so3_exp({0, 0, ts}), {100 * ts, 0, 0}};
  s.velocity_mm_s = {100, 0, 0};
  s.angular_velocity_rad_s = {0, 0, 1};
  return s;
}

TEST(PoseHistory, InterpolatesUniformMotionExactly) {
  PoseHistory h(64, 50 * kMs);
  for (int i = 0; i < 40; ++i) ASSERT_TRUE(h.push(uniform_state(i * 25 * kMs)));
  for (std::int64_t t = 0; t <= 39 * 25 * kMs; t += 3 * kMs + 17) {
    const auto a = h.at(t);
    ASSERT_TRUE(a.ok()) << t;
    const FilteredPose truth = uniform_state(t);
    EXPECT_NEAR((a.pose.T_field_sensor.translation_mm - truth.T_field_sensor.translation_mm).norm(), 0, 1e-9);
    EXPECT_LT(angle_between(a.pose.T_field_sensor.rotation, truth.T_field_sensor.rotation), 1e-9);
    EXPECT_FALSE(a.pose.predicted);
  }
}

TEST(PoseHistory, HermiteBeatsLinearOnCurvedMotion) {
  // Samples of a circle (r = 50 mm, 2 rad/s) at 40 Hz with exact velocities.
  PoseHistory h(64, 50 * kMs);
  auto state = [](std::int64_t t) {
    const double a = 2.0 * static_cast<double>(t) * 1e-9;
    FilteredPose s;
    s.t_ns = t;
    s.has_position = s.has_orientation = true;
    s.T_field_sensor.translation_mm = {50 * std::cos(a), 50 * std::sin(a), 0};
    s.velocity_mm_s = {-100 * std::sin(a), 100 * std::cos(a), 0};
    return s;
  };
  for (int i = 0; i < 40; ++i) ASSERT_TRUE(h.push(state(i * 25 * kMs)));
  double worst = 0;
  for (std::int64_t t = 25 * kMs; t < 39 * 25 * kMs; t += kMs)
    worst =
        std::max(worst, (h.at(t).pose.T_field_sensor.translation_mm - state(t).T_field_sensor.translation_mm).norm());
  // Chord error of linear interpolation would be r (1 - cos(w T / 2)) = 0.031 mm.
  EXPECT_LT(worst, 0.031 / 10);
}

TEST(PoseHistory, HermiteInRotationBeatsSlerpOnASwingingScope) {
  // A scope swinging about two axes at once (0.3 rad at 0.8 Hz, 0.2 rad at 1.3 Hz: 8 and
  // 13 rad/s^2 at the turns), sampled at 40 Hz with exact body rates; slerp ignores the rates.
  const auto rotation = [](double ts) {
    return so3_exp(
        {0.3 * std::sin(2 * std::numbers::pi * 0.8 * ts), 0.2 * std::sin(2 * std::numbers::pi * 1.3 * ts), 0.05 * ts});
  };
  const auto state = [&](std::int64_t t) {
    const double ts = static_cast<double>(t) * 1e-9, d = 1e-6;
    FilteredPose s;
    s.t_ns = t;
    s.has_position = s.has_orientation = true;
    s.T_field_sensor.rotation = rotation(ts);
    s.angular_velocity_rad_s = so3_log(rotation(ts - d).conjugate() * rotation(ts + d)) / (2 * d);
    return s;
  };
  PoseHistory h(128, 50 * kMs);
  for (int i = 0; i < 80; ++i) ASSERT_TRUE(h.push(state(i * 25 * kMs)));
  double worst = 0, worst_slerp = 0;
  for (std::int64_t t = 25 * kMs; t < 79 * 25 * kMs; t += kMs + 311) {
    const double ts = static_cast<double>(t) * 1e-9;
    const std::int64_t t0 = t / (25 * kMs) * 25 * kMs;
    const double u = static_cast<double>(t - t0) / static_cast<double>(25 * kMs);
    worst = std::max(worst, angle_between(h.at(t).pose.T_field_sensor.rotation, rotation(ts)));
    const double t0s = static_cast<double>(t0) * 1e-9;
    const Eigen::Quaterniond slerped = slerp(rotation(t0s), rotation(t0s + 0.025), u);
    worst_slerp = std::max(worst_slerp, angle_between(slerped, rotation(ts)));
  }
  EXPECT_GT(worst_slerp, 5e-4);  // 0.07 deg, 0.7 px at f = 560 px: the error this removes
  EXPECT_LT(worst, worst_slerp / 100) << worst << " rad against slerp's " << worst_slerp;
}

TEST(PoseHistory, PredictsToTheHorizonThenSaysNotYet) {
  PoseHistory h(16, 50 * kMs);
  EXPECT_EQ(h.at(0).reason, NoPose::not_initialised);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(h.push(uniform_state(i * 25 * kMs)));
  const std::int64_t newest = 9 * 25 * kMs;
  const auto p = h.at(newest + 50 * kMs);
  ASSERT_TRUE(p.ok());
  EXPECT_TRUE(p.pose.predicted);
  EXPECT_NEAR(
      (p.pose.T_field_sensor.translation_mm - uniform_state(newest + 50 * kMs).T_field_sensor.translation_mm).norm(), 0,
      1e-9);
  const auto late = h.at(newest + 50 * kMs + 1);
  EXPECT_EQ(late.reason, NoPose::not_yet);
  EXPECT_EQ(describe(late.reason), "no pose yet: tracker data is later than the prediction horizon");
  EXPECT_EQ(h.at(-1).reason, NoPose::before_oldest);
}

TEST(PoseHistory, RingKeepsTheNewestAndRefusesOlderStates) {
  PoseHistory h(8, 50 * kMs);
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(h.push(uniform_state(i * 25 * kMs)));
  EXPECT_EQ(h.size(), 8u);
  EXPECT_EQ(h.at(11 * 25 * kMs).reason, NoPose::before_oldest);
  EXPECT_TRUE(h.at(12 * 25 * kMs).ok());
  EXPECT_FALSE(h.push(uniform_state(5 * 25 * kMs)));
  EXPECT_EQ(h.refused(), 1u);
}

TEST(PoseHistory, MissingToolAndFlagsReachTheAnswer) {
  PoseHistory h(16, 50 * kMs);
  ASSERT_TRUE(h.push(uniform_state(0)));
  FilteredPose rejected = uniform_state(25 * kMs);
  rejected.flags = kPoseRejected;
  ASSERT_TRUE(h.push(rejected));
  ASSERT_TRUE(h.push(uniform_state(50 * kMs)));
  ASSERT_TRUE(h.push_missing(75 * kMs));
  EXPECT_EQ(h.at(10 * kMs).pose.flags, kPoseRejected);  // between a good and a rejected state
  EXPECT_EQ(h.at(40 * kMs).pose.flags, kPoseRejected);
  EXPECT_EQ(h.at(60 * kMs).reason, NoPose::tool_missing);  // the tool was gone by 75 ms
  EXPECT_EQ(h.at(80 * kMs).reason, NoPose::tool_missing);
  ASSERT_TRUE(h.push(uniform_state(100 * kMs)));
  EXPECT_EQ(h.at(90 * kMs).reason, NoPose::tool_missing);
  EXPECT_TRUE(h.at(110 * kMs).ok());
}

}  // namespace
}  // namespace lapnav::core

namespace lapnav::core {
namespace {

// A "tool missing" answer says why as of the time asked, not as of the newest sample.
TEST(PoseHistory, MissingMarksKeepTheirReason) {
  PoseHistory h(64, 50 * kMs);
  ASSERT_TRUE(h.push(uniform_state(0)));
  ASSERT_TRUE(h.push_missing(25 * kMs, kPoseOutOfVolume));
  ASSERT_TRUE(h.push_missing(50 * kMs));
  ASSERT_TRUE(h.push(uniform_state(75 * kMs)));
  EXPECT_EQ(h.at(10 * kMs).reason, NoPose::tool_missing);
  EXPECT_EQ(h.at(10 * kMs).pose.flags, kPoseOutOfVolume);  // between a pose and the out-of-volume mark
  EXPECT_EQ(h.at(60 * kMs).reason, NoPose::tool_missing);
  EXPECT_EQ(h.at(60 * kMs).pose.flags, 0);  // between the plain mark and a pose
  ASSERT_TRUE(h.push_missing(100 * kMs, kPoseOutOfVolume));
  EXPECT_EQ(h.at(120 * kMs).pose.flags, kPoseOutOfVolume);  // past the newest, a mark
}

}  // namespace
}  // namespace lapnav::core
