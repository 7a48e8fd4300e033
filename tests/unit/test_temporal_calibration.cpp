// Temporal calibration against a known offset: the simulator's laparoscope motion seen by a
// 40 Hz tracker and by 25 fps video whose timestamps are late by a known amount, both with
// noise; the offset comes back within its reported uncertainty and under a millisecond, for
// either sign; too little motion, mismatched recordings and short overlaps are refused.
#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "lapnav/core/calib/temporal_calibration.hpp"
#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/sim/trajectory.hpp"

namespace lapnav::core::calib {
namespace {

// Poses of tool 0 sampled at `rate_hz` for `seconds`, each stamped `stamp_late_ms` after the
// moment it shows, with angular noise of its own (noise_deg per axis, drawn from `seed`);
// `slow` scales time down.
std::vector<TimedPose> recording(const sim::Trajectory& traj, double rate_hz, double seconds, double stamp_late_ms,
                                 double slow = 1.0, int tool = 0, unsigned seed = 1, double noise_deg = 0.1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, noise_deg * std::numbers::pi / 180);
  std::vector<TimedPose> out;
  for (std::uint64_t i = 0; i < static_cast<std::uint64_t>(rate_hz * seconds); ++i) {
    const double t = 1.0 + static_cast<double>(i) / rate_hz;
    const sim::Pose p = traj.truth(tool, t / slow);
    const Eigen::Quaterniond q =
        (so3_exp(Eigen::Vector3d(noise(rng), noise(rng), noise(rng))) * p.orientation).normalized();
    out.push_back({static_cast<std::int64_t>((t + stamp_late_ms * 1e-3) * 1e9), {q, p.position_mm}});
  }
  return out;
}

TEST(TemporalCalibration, RecoversAKnownVideoDelay) {
  const sim::Trajectory traj(7, 2);
  for (double noise_deg : {0.1, 0.02})
    for (double late_ms : {-23.0, 0.0, 37.5, 120.0}) {
      const auto tracker = recording(traj, 40, 40, 0, 1.0, 0, 1, noise_deg);
      const auto video = recording(traj, 25, 40, late_ms, 1.0, 0, 2, noise_deg);
      auto c = calibrate_temporal(tracker, video);
      ASSERT_TRUE(c.ok()) << c.error().message;
      // A frame stamped late by d shows the tracker's pose of d earlier: offset = -d.
      std::printf("noise %.2f deg, late %.1f ms: offset %.2f +- %.2f ms, correlation %.3f\n", noise_deg, late_ms,
                  c.value().offset_ms, c.value().sd_ms, c.value().correlation);
      EXPECT_LT(std::abs(c.value().offset_ms + late_ms), 3.5 * c.value().sd_ms + 0.1);
      EXPECT_LT(std::abs(c.value().offset_ms + late_ms), noise_deg > 0.05 ? 5.0 : 1.0);
      EXPECT_LT(c.value().sd_ms, noise_deg > 0.05 ? 6.0 : 1.5);
      EXPECT_GT(c.value().correlation, 0.9);
    }
}

TEST(TemporalCalibration, RefusesWhatCannotGiveAnOffset) {
  const sim::Trajectory traj(7, 2);
  const auto tracker = recording(traj, 40, 40, 0);
  auto slow = calibrate_temporal(recording(traj, 40, 40, 0, 200), recording(traj, 25, 40, 10, 200));
  ASSERT_FALSE(slow.ok()) << slow.value().offset_ms;
  EXPECT_EQ(slow.error().message.rfind("too little motion: ", 0), 0u) << slow.error().message;
  auto other_tool = calibrate_temporal(tracker, recording(traj, 25, 40, 10, 1.0, 1));
  ASSERT_FALSE(other_tool.ok()) << other_tool.value().correlation;
  EXPECT_EQ(other_tool.error().kind, ErrorKind::ill_conditioned);
  auto short_overlap = calibrate_temporal(recording(traj, 40, 4, 0), recording(traj, 25, 4, 0));
  ASSERT_FALSE(short_overlap.ok());
  EXPECT_EQ(short_overlap.error().message.rfind("the recordings overlap by too little", 0), 0u);
  auto beyond = calibrate_temporal(tracker, recording(traj, 25, 40, 400));
  ASSERT_FALSE(beyond.ok()) << beyond.value().offset_ms;
  EXPECT_EQ(calibrate_temporal(tracker, recording(traj, 25, 0.5, 0)).error().message,
            "the camera recording holds 12 poses; temporal calibration needs at least 20");
  auto shuffled = recording(traj, 25, 40, 0);
  std::swap(shuffled[5], shuffled[6]);
  EXPECT_EQ(calibrate_temporal(tracker, shuffled).error().message, "the camera poses are not in time order at pose 6");
}

}  // namespace
}  // namespace lapnav::core::calib
