#pragma once
// Camera calibration files in OpenCV's FileStorage YAML, so OpenCV's own tools read
// them: camera_matrix (3x3), distortion_coefficients (1x5, 1x8 for the rational model, 1x4
// k1..k4 for a fisheye, as cv::fisheye takes them), image_width, image_height; plus lapnav's
// lens_model (standard, rational, fisheye: a file without it is read as OpenCV writes, radial-
// tangential) and figures under their own keys (rms_px,
// invertible_radius_px, parameter_sd, views, coverage, warnings, pattern, calibrated_at).
#include <string>

#include "lapnav/core/calib/camera_calibration.hpp"

namespace lapnav::io {

struct CameraFileInfo {
  std::string pattern;        // e.g. "chessboard:9x6:25"
  std::string calibrated_at;  // ISO 8601, UTC
};

core::Status write_camera_calibration(const std::string& path, const core::calib::CameraCalibration& calibration,
                                      const CameraFileInfo& info);

// The lens a calibration file describes. A missing key, a matrix of the wrong shape, a
// non-finite or non-positive focal length: refused, naming the file and the key.
core::Result<core::CameraModel> read_camera_model(const std::string& path);

const char* lens_model_name(core::calib::LensModel model);

}  // namespace lapnav::io
