#pragma once
// Checks shared by the calibration tests: whether reported standard deviations are honest
// (they match the spread of the errors over repeated trials), how far a computed
// undistortion map is from OpenCV's, and a simulated target's image as the detector reads it.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/sim/calibration_target.hpp"

namespace lapnav::testing {

// Per parameter: the sum of squared errors against the truth and of reported variances.
struct Spread {
  std::map<std::string, std::pair<double, double>> sums;
  void add(const std::string& name, double error, double sd) {
    sums[name].first += error * error;
    sums[name].second += sd * sd;
  }
};

// The RMS error over the RMS reported sd is 1 when the sd is honest; each parameter's must
// lie within [low, high].
inline void expect_honest(const Spread& s, double low, double high) {
  for (const auto& [name, sums] : s.sums) {
    const double ratio = std::sqrt(sums.first / sums.second);
    std::printf("%s: spread / reported sd = %.2f\n", name.c_str(), ratio);
    EXPECT_GT(ratio, low) << name;
    EXPECT_LT(ratio, high) << name;
  }
}

// The largest difference, in either coordinate, between a map and OpenCV's (CV_32FC1 x and y).
inline double worst_difference(const core::UndistortionMap& map, const cv::Mat& mx, const cv::Mat& my) {
  double worst = 0;
  for (int v = 0; v < mx.rows; ++v)
    for (int u = 0; u < mx.cols; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * map.width + static_cast<std::size_t>(u);
      worst = std::max({worst, static_cast<double>(std::abs(map.source_x[i] - mx.at<float>(v, u))),
                        static_cast<double>(std::abs(map.source_y[i] - my.at<float>(v, u)))});
    }
  return worst;
}

// The target rendered through `camera`, in 8-bit grey.
inline cv::Mat rendered_grey(const sim::CalibrationTarget& target, const core::CameraModel& camera) {
  std::vector<std::uint8_t> rgb;
  sim::render_target(target, camera, rgb);
  cv::Mat grey;
  cv::cvtColor(cv::Mat(static_cast<int>(camera.height), static_cast<int>(camera.width), CV_8UC3, rgb.data()), grey,
               cv::COLOR_RGB2GRAY);
  return grey;
}

}  // namespace lapnav::testing
