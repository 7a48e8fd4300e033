// Digitising fiducials with a tracked pointer: a pointer held on five fiducials in
// turn, with hand tremor, gives five points, each within a fraction of a millimetre of the
// fiducial it touched; a hold too short, too shaky or broken by a tracking gap gives none.
#include <gtest/gtest.h>

#include <random>

#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/core/registration/digitisation.hpp"

namespace lapnav::core::registration {
namespace {

const Eigen::Vector3d kTip(2.0, -1.5, 160.0);  // the pivot-calibrated tip in the pointer's frame

// The pointer's pose with its tip at `at`, tilted by `tilt` (rad) about a fixed axis.
Pose touching(const Eigen::Vector3d& at, double tilt) {
  const Eigen::Quaterniond r(Eigen::AngleAxisd(tilt, Eigen::Vector3d(1, 0.4, 0).normalized()));
  return {r, at - r * kTip};
}

struct Recording {
  std::vector<calib::TimedPose> poses;
  std::vector<Eigen::Vector3d> fiducials;
};

// 40 Hz: each fiducial held for hold_s with tremor (per axis, mm) while the pointer rocks a
// little about its tip, then 1.5 s of moving to the next.
Recording recording(double hold_s, double tremor_mm, unsigned seed) {
  Recording r;
  r.fiducials = {{-160, -310, 1180}, {-40, -330, 1175}, {80, -300, 1185}, {-150, -180, 1120}, {70, -190, 1110}};
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, tremor_mm);
  std::int64_t t = 0;
  const std::int64_t dt = 25'000'000;
  for (std::size_t f = 0; f < r.fiducials.size(); ++f) {
    for (double s = 0; s < hold_s; s += 0.025, t += dt)
      r.poses.push_back(
          {t, touching(r.fiducials[f] + Eigen::Vector3d(n(rng), n(rng), n(rng)), 0.3 + 0.05 * std::sin(3 * s))});
    if (f + 1 == r.fiducials.size()) break;
    for (double s = 0; s < 1.5; s += 0.025, t += dt) {
      const double a = s / 1.5;
      r.poses.push_back({t, touching((1 - a) * r.fiducials[f] + a * r.fiducials[f + 1] +
                                         Eigen::Vector3d(0, 0, 40 * std::sin(3.1416 * a)),
                                     0.3)});
    }
  }
  return r;
}

TEST(Digitisation, EachHeldFiducialGivesOnePointOnIt) {
  const Recording r = recording(2.0, 0.08, 1);
  const auto points = still_points(r.poses, kTip);
  ASSERT_EQ(points.size(), r.fiducials.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    EXPECT_LT((points[i].tip_mm - r.fiducials[i]).norm(), 0.1) << i;  // the mean of ~80 samples of 0.14 mm RMS tremor
    EXPECT_LT(points[i].spread_rms_mm, 0.25);
    EXPECT_GE(points[i].samples, 70u);
    EXPECT_GT(points[i].t_last_ns - points[i].t_first_ns, 1'500'000'000);
  }
}

TEST(Digitisation, ShortShakyOrInterruptedHoldsGiveNoPoint) {
  EXPECT_TRUE(still_points(recording(0.6, 0.08, 2).poses, kTip).empty());  // under the 1 s window
  EXPECT_TRUE(still_points(recording(2.0, 0.6, 3).poses, kTip).empty());   // a hand that shakes 1 mm RMS
  // A 0.5 s tracking gap in the middle of every hold splits it into two windows under 1 s.
  Recording gappy = recording(1.6, 0.05, 4);
  std::vector<calib::TimedPose> kept;
  for (const auto& p : gappy.poses) {
    const std::int64_t into = p.t_ns % 3'100'000'000;  // each hold starts a 3.1 s period
    if (into < 550'000'000 || into > 1'050'000'000) kept.push_back(p);
  }
  EXPECT_TRUE(still_points(kept, kTip).empty());
  // A wrong tip offset makes the rocking pointer's "tip" move: no still window.
  EXPECT_TRUE(still_points(recording(2.0, 0.05, 5).poses, kTip + Eigen::Vector3d(0, 0, 25)).empty());
}

}  // namespace
}  // namespace lapnav::core::registration
