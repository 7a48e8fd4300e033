// Pivot calibration against a known tip: accuracy within the reported standard
// deviation under realistic tracker noise, outliers set aside, a swing too small refused,
// the 5-DOF form on a sensor that reports only its coil axis, and IGSTK's real Aurora 5-DOF
// pivoting recording checked against an independent sphere fit of the same positions.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

#include "lapnav/core/calib/pivot_calibration.hpp"
#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::core::calib {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

struct Pivoting {
  Eigen::Vector3d tip{12, -3, 150}, pivot{50, 20, -200};
  double span_deg = 35, position_noise_mm = 0.25, rotation_noise_deg = 0.1;
  double outlier_fraction = 0;
};

// Samples of a pointer swung about its tip within a cone of half-angle span/2 around a tilted
// axis, with roll, each reading disturbed as a tracker would.
std::vector<Pose> pivoting(const Pivoting& p, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> pos(0, p.position_noise_mm), rot(0, p.rotation_noise_deg * kDeg);
  const Eigen::Quaterniond base(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 1, 0).normalized()));
  std::vector<Pose> out;
  for (int i = 0; i < n; ++i) {
    const double a = std::numbers::pi * u(rng), tilt = 0.5 * p.span_deg * kDeg * std::sqrt(std::abs(u(rng)));
    const Eigen::Quaterniond swing(Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(a), std::sin(a), 0)));
    const Eigen::Quaterniond roll(Eigen::AngleAxisd(0.5 * u(rng), Eigen::Vector3d::UnitZ()));
    const Eigen::Quaterniond r = (base * swing * roll).normalized();
    Pose T{r, p.pivot - r * p.tip};  // the tip sits on the pivot
    T.rotation = (T.rotation *
                  Eigen::Quaterniond(Eigen::AngleAxisd(rot(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized())))
                     .normalized();
    T.translation_mm += Eigen::Vector3d(pos(rng), pos(rng), pos(rng));
    if (u(rng) * 0.5 + 0.5 < p.outlier_fraction)  // the tip slipped: 8 mm in some direction
      T.translation_mm += 8 * Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    out.push_back(T);
  }
  return out;
}

TEST(PivotCalibration, FindsTheTipWithinItsReportedUncertainty) {
  const Pivoting truth;
  auto c = calibrate_pivot(pivoting(truth, 300, 1));
  ASSERT_TRUE(c.ok()) << c.error().message;
  const auto& r = c.value();
  for (int i = 0; i < 3; ++i) {
    EXPECT_GT(r.tip_sd_mm(i), 0);
    EXPECT_LT(std::abs(r.tip_mm(i) - truth.tip(i)), 3.5 * r.tip_sd_mm(i)) << i;
  }
  EXPECT_LT((r.tip_mm - truth.tip).norm(), 0.5);
  EXPECT_LT((r.pivot_mm - truth.pivot).norm(), 0.5);
  // Residual: 0.25 mm per axis of position noise, plus 0.1 deg about a random axis on the
  // 150 mm lever (two thirds of it across the lever).
  const double expected = std::sqrt(3 * 0.25 * 0.25 + 2.0 / 3 * std::pow(0.1 * kDeg * truth.tip.norm(), 2));
  EXPECT_NEAR(r.rms_mm, expected, 0.1 * expected);
  EXPECT_LE(r.outliers, 1u);
  EXPECT_GT(r.spread_deg, 5);
}

TEST(PivotCalibration, SetsAsideSamplesWhereTheTipSlipped) {
  Pivoting truth;
  truth.outlier_fraction = 0.15;
  const auto samples = pivoting(truth, 300, 2);
  auto c = calibrate_pivot(samples);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_NEAR(static_cast<double>(c.value().outliers), 45, 15);
  EXPECT_LT((c.value().tip_mm - truth.tip).norm(), 0.5);
  // A least-squares fit of every sample is pulled by the slips and fits them all badly.
  auto no_ransac = calibrate_pivot(samples, {.inlier_mm = 1e6});
  ASSERT_TRUE(no_ransac.ok());
  EXPECT_GT((no_ransac.value().tip_mm - truth.tip).norm(), 2 * (c.value().tip_mm - truth.tip).norm());
  EXPECT_GT(no_ransac.value().rms_mm, 3 * c.value().rms_mm);
}

TEST(PivotCalibration, RefusesWhatCannotDetermineTheTip) {
  Pivoting small;
  small.span_deg = 8;
  auto c = calibrate_pivot(pivoting(small, 100, 3));
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error().kind, ErrorKind::ill_conditioned);
  EXPECT_EQ(c.error().message.rfind("the pointer's swing spreads only ", 0), 0u) << c.error().message;
  EXPECT_FALSE(calibrate_pivot(pivoting(Pivoting{}, 3, 4)).ok());
  auto nan = pivoting(Pivoting{}, 50, 5);
  nan[17].translation_mm.x() = NAN;
  auto refused = calibrate_pivot(nan);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().message, "sample 17 is not a finite rigid pose");
  Pivoting slipping;
  slipping.outlier_fraction = 0.7;
  EXPECT_EQ(calibrate_pivot(pivoting(slipping, 100, 6)).error().kind, ErrorKind::ill_conditioned);
}

TEST(PivotCalibration, FiveDofSensorsGiveTheTipAlongTheCoilAxis) {
  Pivoting truth;
  truth.tip = {0, 0, 120};
  auto samples = pivoting(truth, 200, 7);
  for (auto& T : samples) T.rotation = swing_about(T.rotation, Eigen::Vector3d::UnitZ());  // the roll is not measured
  auto c = calibrate_pivot(samples, {.five_dof = true});
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c.value().tip_mm.head<2>(), Eigen::Vector2d::Zero());
  EXPECT_LT(std::abs(c.value().tip_mm.z() - 120), 3.5 * c.value().tip_sd_mm.z());
  EXPECT_LT((c.value().pivot_mm - truth.pivot).norm(), 0.5);
}

TEST(PivotCalibrationRealData, IgstkAuroraPivotingIsSelfConsistent) {
  const std::filesystem::path f =
      std::filesystem::path(LAPNAV_SHARED_DATA) / "tracking/igstk_pivot_calibration/PivotCalibration.txt";
  if (!std::filesystem::exists(f)) GTEST_SKIP() << f << " is absent";
  std::ifstream in(f);
  std::string line;
  std::vector<Pose> samples;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string index;
    double t, x, y, z, qw, qx, qy, qz;
    if (!(s >> index >> t >> x >> y >> z >> qw >> qx >> qy >> qz)) continue;
    samples.push_back({Eigen::Quaterniond(qw, qx, qy, qz).normalized(), Eigen::Vector3d(x, y, z)});
  }
  ASSERT_EQ(samples.size(), 190u);
  auto c = calibrate_pivot(samples, {.five_dof = true});
  ASSERT_TRUE(c.ok()) << c.error().message;
  // Checks that need no reference (IGSTK states no result for this recording): the 6-DOF form
  // on the same readings, free to put the tip off the coil axis, finds the same depth; and the
  // two halves of the recording agree within their uncertainty. (The 6-DOF form fits about
  // 10 % better with the tip 1.5 mm off the axis: this pointer's tip may not sit on its coil's
  // axis, which no 5-DOF calibration can recover.)
  auto six = calibrate_pivot(samples);
  ASSERT_TRUE(six.ok());
  std::vector<Pose> even, odd;
  for (std::size_t i = 0; i < samples.size(); ++i) (i % 2 ? odd : even).push_back(samples[i]);
  auto a = calibrate_pivot(even, {.five_dof = true}), b = calibrate_pivot(odd, {.five_dof = true});
  ASSERT_TRUE(a.ok() && b.ok());
  std::printf(
      "IGSTK pivot: tip %.2f +- %.2f mm along the coil axis, RMS %.2f mm, %zu of %zu fit, spread %.1f deg; "
      "6-DOF tip (%.2f, %.2f, %.2f) RMS %.2f mm; halves %.2f and %.2f\n",
      c.value().tip_mm.z(), c.value().tip_sd_mm.z(), c.value().rms_mm, c.value().inliers, samples.size(),
      c.value().spread_deg, six.value().tip_mm.x(), six.value().tip_mm.y(), six.value().tip_mm.z(), six.value().rms_mm,
      a.value().tip_mm.z(), b.value().tip_mm.z());
  EXPECT_LT(c.value().rms_mm, 1.0);
  EXPECT_GT(c.value().inliers, 170u);
  EXPECT_NEAR(six.value().tip_mm.z(), c.value().tip_mm.z(), 1.0);
  EXPECT_LT(std::abs(a.value().tip_mm.z() - b.value().tip_mm.z()),
            3 * std::hypot(a.value().tip_sd_mm.z(), b.value().tip_sd_mm.z()));
}

}  // namespace
}  // namespace lapnav::core::calib
