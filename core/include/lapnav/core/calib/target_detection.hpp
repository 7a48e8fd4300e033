#pragma once
// Finding a calibration pattern in a grey image, with OpenCV: chessboard corners
// (findChessboardCorners, then cornerSubPix), asymmetric circle grids (findCirclesGrid), and
// ChArUco boards where the build has them (charuco.hpp), which may be seen in part.
// A chessboard view is refused as blurred when OpenCV's edge-width estimate
// (estimateChessboardSharpness: pixels from 10 % to 90 % of a black-to-white step) is too
// large a fraction of a square as imaged. OpenCV's guidance, "below about 3 pixels", holds
// for VGA images; a sharp 1080p laparoscope image of 46-px squares has 8-px edges (the UCL
// set), so the limit is relative to the squares.
#include <opencv2/core/mat.hpp>

#include <optional>

#include "lapnav/core/calib/pattern.hpp"
#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"

namespace lapnav::core::calib {

struct DetectionOptions {
  double max_edge_fraction = 0.25;  // edge width / square size in the image; chessboards only
  int subpixel_window = 0;          // cornerSubPix half-window in px; 0: a quarter of the square as imaged
};

struct Detection {
  std::vector<Eigen::Vector2d> image_px;
  std::vector<int> ids;                 // which of pattern_points_mm() each is
  std::optional<double> edge_width_px;  // chessboards only
  std::optional<double> square_px;      // the median distance between neighbouring corners
};

// The detection, or why there is none: the pattern is not (fully) in view, or the view is
// too blurred to trust. `grey` is 8-bit, one channel.
Result<Detection> detect_pattern(const cv::Mat& grey, const Pattern& pattern, const DetectionOptions& options = {});

// The target points of a detection's features, in its order.
std::vector<Eigen::Vector3d> target_points_mm(const Pattern& pattern, const Detection& detection);

// The target's pose in the camera (T_camera_target) from its detected features through a
// calibrated lens: OpenCV's solvePnP (IPPE for a planar target, then Levenberg-Marquardt),
// with the RMS reprojection error so a wrong detection can be told.
struct TargetPose {
  Pose T_camera_target;
  double rms_px = 0;
};
Result<TargetPose> target_pose(const CameraModel& lens, const std::vector<Eigen::Vector2d>& image_px,
                               const std::vector<Eigen::Vector3d>& target_mm);

}  // namespace lapnav::core::calib
