// Undistortion maps (thesis sec. 4.3.2): the exact map agrees with OpenCV's own for the same
// lens; the grid-of-quads approximation's error falls as 1/N^2 and is measured for N = 4 ...
// 128; and the model's invertible region is where the radial image stops growing.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "calibration_checks.hpp"
#include "lapnav/core/calib/opencv_conversions.hpp"
#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/sim/calibration_target.hpp"

namespace lapnav::core {
namespace {

TEST(Undistortion, TheExactMapIsOpenCVs) {
  CameraModel lens = sim::default_sim_camera(720, 576);
  lens.k3 = 0.01;
  const auto map = make_undistortion_map(lens, pinhole_of(lens));
  const cv::Matx33d k = calib::camera_matrix(lens);
  const std::vector<double> d = calib::distortion_vector(lens);
  cv::Mat mx, my;
  cv::initUndistortRectifyMap(k, d, cv::noArray(), k, {720, 576}, CV_32FC1, mx, my);
  EXPECT_LT(testing::worst_difference(map, mx, my), 2e-3);  // float rounding of coordinates in the hundreds
}

TEST(Undistortion, GridOfQuadsErrorFallsAsOneOverNSquared) {
  const CameraModel lens = sim::default_sim_camera(720, 576);
  double previous = INFINITY;
  for (int n = 4; n <= 128; n *= 2) {
    const GridError e = grid_error(lens, pinhole_of(lens), n);
    std::printf("N = %3d: max %.4f px, RMS %.4f px\n", n, e.max_px, e.rms_px);
    EXPECT_LT(e.max_px, previous);
    if (n >= 16) {
      EXPECT_NEAR(previous / e.max_px, 4.0, 1.0) << n;  // bilinear interpolation is second order
    }
    previous = e.max_px;
  }
  EXPECT_LT(grid_error(lens, pinhole_of(lens), 32).max_px, 0.1);  // the default grid (0.068 px) on this PAL lens
  // No distortion: the grid is exact.
  EXPECT_LT(grid_error(pinhole_of(lens), pinhole_of(lens), 4).max_px, 1e-9);
}

TEST(Undistortion, TheInvertibleRegionEndsWhereTheRadialImageFolds) {
  CameraModel strong;
  strong.k1 = -1.0;  // r (1 - r^2) peaks at r = 1/sqrt(3), where it is 2 / (3 sqrt(3))
  EXPECT_NEAR(invertible_radius(strong, 3.0), 2 / (3 * std::sqrt(3.0)), 1e-5);
  EXPECT_TRUE(strong.undistort({0.38, 0}).has_value());
  EXPECT_FALSE(strong.undistort({0.39, 0}).has_value());
  const CameraModel gentle = sim::default_sim_camera(720, 576);  // 1 - 0.75 r^2 + 0.4 r^4 > 0: it never folds
  EXPECT_EQ(invertible_radius(gentle, beyond_the_image(gentle)), beyond_the_image(gentle));
  // The PAL image's farthest corner, (363, 290) px from the principal point at f = 648: 0.72.
  EXPECT_NEAR(beyond_the_image(gentle), 1.5 * std::hypot(363.2, 290.6) / 648, 1e-3);
}

}  // namespace
}  // namespace lapnav::core
