// The fisheye lens model (wide-angle laparoscopes; Kannala-Brandt's equidistant model
// as cv::fisheye has it): it is OpenCV's to rounding, its inverse holds out to 90 deg and
// refuses beyond, calibration recovers a 120-deg lens within its reported uncertainty (which
// matches the spread over trials), and a rendered fisheye view gives the target's pose.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>

#include "calibration_checks.hpp"
#include "lapnav/core/calib/camera_calibration.hpp"
#include "lapnav/core/calib/opencv_conversions.hpp"
#include "lapnav/core/calib/target_detection.hpp"
#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/sim/calibration_scenes.hpp"
#include "lapnav/sim/calibration_target.hpp"

namespace lapnav::core::calib {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

double truth_of(const CameraModel& c, const std::string& name) {
  const std::map<std::string, double> m{{"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy},
                                        {"k1", c.k1}, {"k2", c.k2}, {"k3", c.k3}, {"k4", c.k4}};
  return m.at(name);
}

TEST(Fisheye, ProjectionIsOpenCVsAndItsInverseHoldsOutToNinetyDegrees) {
  const CameraModel lens = sim::default_sim_fisheye(720, 576);
  const cv::Matx33d k = camera_matrix(lens);
  const std::vector<double> d = distortion_vector(lens);
  ASSERT_EQ(d.size(), 4u);
  std::vector<cv::Point3d> rays;
  for (double theta = 0; theta < 89.5 * kDeg; theta += 2.5 * kDeg)
    for (double phi = 0; phi < 2 * std::numbers::pi; phi += 0.7)
      rays.emplace_back(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
  std::vector<cv::Point2d> theirs;
  cv::fisheye::projectPoints(rays, theirs, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, d);
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const Eigen::Vector3d ray(rays[i].x, rays[i].y, rays[i].z);
    const auto ours = lens.project(ray);
    ASSERT_TRUE(ours);
    EXPECT_LT((*ours - Eigen::Vector2d(theirs[i].x, theirs[i].y)).norm(), 1e-9);
    const auto back = lens.undistort(lens.from_pixel(*ours));  // the ray again, on z = 1
    ASSERT_TRUE(back) << "theta " << std::acos(ray.z()) / kDeg;
    EXPECT_LT((back->homogeneous().normalized() - ray).norm(), 1e-9);
  }
  // The image radius at 90 deg is the most this lens shows: beyond it there is no ray in
  // front of the camera, and the inverse says so instead of wrapping round.
  const double rd90 = lens.distort({1e12, 0}).x();
  EXPECT_NEAR(invertible_radius(lens, 10.0), rd90, 1e-3);
  EXPECT_FALSE(lens.undistort({1.01 * rd90, 0}));
  EXPECT_FALSE(lens.undistort({NAN, 0}));
  // A lens whose polynomial turns back before 90 deg inverts only up to the turn.
  CameraModel folding = lens;
  folding.k1 = -0.3, folding.k2 = folding.k3 = 0;  // theta (1 - 0.3 theta^2) peaks at theta = 1.054
  const double peak = 1.054 * (1 - 0.3 * 1.054 * 1.054);
  EXPECT_NEAR(invertible_radius(folding, 10.0), peak, 2e-4);
  EXPECT_TRUE(folding.undistort({0.99 * peak, 0}));
  EXPECT_FALSE(folding.undistort({1.01 * peak, 0}));
}

TEST(Fisheye, TheUndistortionMapIsOpenCVs) {
  const CameraModel lens = sim::default_sim_fisheye(720, 576);
  CameraModel corrected = pinhole_of(lens);
  corrected.fx = corrected.fy = 0.25 * 720;  // a pinhole cannot show 120 deg at the lens' own scale
  const auto map = make_undistortion_map(lens, corrected);
  cv::Mat mx, my;
  cv::fisheye::initUndistortRectifyMap(camera_matrix(lens), distortion_vector(lens), cv::Matx33d::eye(),
                                       camera_matrix(corrected), {720, 576}, CV_32FC1, mx, my);
  EXPECT_LT(testing::worst_difference(map, mx, my), 2e-3);
}

// Views spread across the wide field and tilted, as one calibrates a fisheye.
std::vector<TargetView> fisheye_views(const CameraModel& lens, int n, double noise_px, unsigned seed) {
  return sim::simulated_target_views(lens, Pattern{}, n, noise_px, seed, 50, 2.4);
}

TEST(Fisheye, CalibrationRecoversTheLensAndItsUncertaintyIsHonest) {
  const CameraModel truth = sim::default_sim_fisheye(720, 576);
  constexpr int kTrials = 16;
  testing::Spread spread;
  for (int t = 0; t < kTrials; ++t) {
    auto c = calibrate_camera(fisheye_views(truth, 15, 0.15, 40 + static_cast<unsigned>(t)), 720, 576,
                              {.model = LensModel::fisheye});
    ASSERT_TRUE(c.ok()) << c.error().message;
    EXPECT_EQ(c.value().camera.distortion, DistortionModel::fisheye);
    EXPECT_NEAR(c.value().rms_px, 0.15 * std::numbers::sqrt2, 0.03);
    ASSERT_EQ(c.value().parameters.size(), 8u);
    for (const auto& p : c.value().parameters) {
      ASSERT_GT(p.sd, 0) << p.name;
      const double e = p.value - truth_of(truth, p.name);
      EXPECT_LT(std::abs(e), 4.5 * p.sd) << p.name << " = " << p.value << " +- " << p.sd;
      spread.add(p.name, e, p.sd);
    }
    for (double rms : c.value().view_rms_px) EXPECT_LT(rms, 0.4);
  }
  testing::expect_honest(spread, 0.55, 1.6);
}

TEST(Fisheye, ARenderedViewGivesTheTargetsPose) {
  const CameraModel lens = sim::default_sim_fisheye(720, 576);
  sim::CalibrationTarget target;
  target.supersample = 2;
  const Eigen::Vector3d centre(4 * target.pattern.spacing_mm, 2.5 * target.pattern.spacing_mm, 0);
  // The board 30 deg off the axis, where the fisheye compresses it, turned partly towards the camera.
  const Eigen::Quaterniond r(Eigen::AngleAxisd(-20 * kDeg, Eigen::Vector3d(0.2, 1, 0).normalized()));
  target.T_camera_target = {r, Eigen::Vector3d(-90, 0, 160) - r * centre};
  auto d = detect_pattern(testing::rendered_grey(target, lens), target.pattern);
  ASSERT_TRUE(d.ok()) << d.error().message;
  const auto truth_px = sim::target_points_px(target, lens);
  double worst = 0;
  for (std::size_t i = 0; i < truth_px.size(); ++i)
    worst = std::max(worst, (d.value().image_px[i] - truth_px[i]).norm());
  // cornerSubPix assumes straight edges near a corner; the fisheye bends them, which costs a
  // few tenths of a pixel here (0.32 px at worst).
  EXPECT_LT(worst, 0.45);
  auto pose = target_pose(lens, d.value().image_px, pattern_points_mm(target.pattern));
  ASSERT_TRUE(pose.ok()) << pose.error().message;
  EXPECT_LT(pose.value().rms_px, 0.25);
  EXPECT_LT((pose.value().T_camera_target.translation_mm - target.T_camera_target.translation_mm).norm(), 0.5);
  EXPECT_LT(pose.value().T_camera_target.rotation.angularDistance(target.T_camera_target.rotation), 0.2 * kDeg);
}

}  // namespace
}  // namespace lapnav::core::calib
