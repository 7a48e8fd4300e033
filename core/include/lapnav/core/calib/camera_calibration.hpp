#pragma once
// Camera intrinsics and lens distortion from views of a planar pattern (thesis sec.
// 4.3.1, Zhang's method as OpenCV's calibrateCamera implements it), with the figures that say
// whether to trust the result: RMS and per-view reprojection error, each parameter's standard
// deviation (from the Jacobian at the optimum, scaled by the residual), a coverage map of where
// features were seen, each view's tilt, and warnings in words.
#include <string>
#include <vector>

#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"

namespace lapnav::core::calib {

enum class LensModel {
  standard,  // k1 k2 p1 p2 k3: the thesis' eq. 4.4
  rational,  // plus k4 k5 k6 in the radial factor's denominator: wide-angle laparoscopes
  fisheye,   // equidistant, k1..k4 of theta (cv::fisheye): beyond about 120 deg
};

struct TargetView {
  std::string name;                        // the image file or frame, for the report
  std::vector<Eigen::Vector2d> image_px;   // detected features
  std::vector<Eigen::Vector3d> target_mm;  // the same features on the target (z = 0)
};

struct CameraCalibrationOptions {
  LensModel model = LensModel::standard;
  std::size_t recommended_views = 10;  // fewer is warned about; fewer than 3 is refused
  int coverage_cols = 8, coverage_rows = 6;
  double min_coverage = 0.6;       // warned below: the edges' distortion is extrapolated
  double min_tilt_deg = 20;        // warned when no view is tilted this much
  double outlier_view_factor = 3;  // a view this many times the median RMS is named
  double max_rms_px = 5;           // refused above: these views are not one camera and pattern
};

struct ParameterEstimate {
  std::string name;
  double value = 0, sd = 0;  // one standard deviation
};

struct CameraCalibration {
  CameraModel camera;
  LensModel model = LensModel::standard;
  double rms_px = 0;
  std::vector<std::string> view_names;
  std::vector<double> view_rms_px;
  std::vector<double> view_tilt_deg;  // angle between the target's normal and the optical axis
  std::vector<Pose> T_camera_target;
  std::vector<ParameterEstimate> parameters;  // fx fy cx cy k1 k2 p1 p2 k3 [k4 k5 k6]; fisheye fx fy cx cy k1..k4
  int coverage_cols = 0, coverage_rows = 0;
  std::vector<int> coverage;  // features per cell, row-major
  double coverage_fraction = 0;
  std::vector<std::string> warnings;

  const ParameterEstimate& parameter(const std::string& name) const;
};

// How many points of the image, on a grid four times finer than the coverage map and in the
// cells where features were seen, the lens cannot undistort (its model folds over there). A
// rational fit can put a pole of its radial factor inside the image while fitting every
// feature; calibrate_camera warns when this is not zero.
int points_without_undistortion(const CameraModel& lens, const std::vector<int>& coverage, int cols, int rows);

Result<CameraCalibration> calibrate_camera(const std::vector<TargetView>& views, std::uint32_t width,
                                           std::uint32_t height, const CameraCalibrationOptions& options = {});

}  // namespace lapnav::core::calib
