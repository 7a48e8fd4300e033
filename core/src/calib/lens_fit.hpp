#pragma once
// What calibrate_camera() needs from an OpenCV fit of one lens model to the views (internal).
#include <opencv2/core.hpp>

#include <vector>

#include "lapnav/core/result.hpp"

namespace lapnav::core::calib {

struct LensFit {
  double rms_px = 0;
  cv::Matx33d k;
  std::vector<double> distortion;       // OpenCV's order for the model
  std::vector<cv::Vec3d> rvecs, tvecs;  // T_camera_target per view
  std::vector<double> view_rms_px;
  std::vector<double> intrinsics_sd;  // fx fy cx cy, then the distortion terms, as printed
};

using ObjectPoints = std::vector<std::vector<cv::Point3d>>;
using ImagePoints = std::vector<std::vector<cv::Point2d>>;

// cv::fisheye::calibrate, with the per-view errors and the parameters' standard deviations it
// does not give: from the Jacobian of cv::fisheye::projectPoints at the optimum, (J^T J)^-1
// scaled by the residual variance over 2N - P degrees of freedom.
Result<LensFit> fit_fisheye(const ObjectPoints& object, const ImagePoints& image, cv::Size size);

}  // namespace lapnav::core::calib
