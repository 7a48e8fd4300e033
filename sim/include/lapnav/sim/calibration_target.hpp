#pragma once
// Calibration targets seen by a known camera: a chessboard, OpenCV's asymmetric
// circle grid, and a ChArUco board (its markers' bits from OpenCV's dictionary; builds with
// the aruco module only). Every sample is rendered by casting its ray through the inverse of
// the lens model (core::CameraModel, thesis eq. 4.1-4.5; LensRays) onto the target plane: a
// pixel whose (S + 1) x (S + 1) lattice, corners and edges included, is one shade is that
// shade, any other is the mean of 4S x 4S samples (at least 8 x 8), the area coverage of the
// pattern's edges. So the features' true pixels are known exactly: target_points_px().
#include <cstdint>
#include <optional>
#include <vector>

#include "lapnav/core/calib/pattern.hpp"
#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/sim/sim_capture_card.hpp"

namespace lapnav::sim {

struct CalibrationTarget {
  core::calib::Pattern pattern;
  double circle_diameter_mm = 14;  // circle grid only; below sqrt(2) s, so circles never touch
  core::Pose T_camera_target;
  int supersample = 2;  // S; corners are then found 0.05 px RMS from the truth, as with 4 (the detector's own error)
  bool draft = false;   // one sample at each pixel's centre, aliased: for frames no one measures
};

// The pixels of the pattern's features (core::calib::pattern_points_mm) through the camera:
// the projection of each inner corner or circle centre.
// (A circle's image is not centred on its centre's image under perspective and distortion;
// a detector that takes blob centroids is biased by that, and the bias is the detector's.)
std::vector<Eigen::Vector2d> target_points_px(const CalibrationTarget& target, const core::CameraModel& camera);

// The unit ray through every pixel corner (u - 0.5, v - 0.5), 0 <= u <= width, 0 <= v <= height,
// by the lens model's exact inverse (CameraModel::undistort). They depend on the lens alone,
// so a painter computes them once and each frame only meets them with the target's plane.
// Between corners the ray is interpolated bilinearly and normalised: within 1e-3 px of the
// exact inverse on the simulated lenses, pinhole and fisheye (tested), where the detectors'
// own error is 0.05 px.
class LensRays {
 public:
  explicit LensRays(const core::CameraModel& camera);
  // The ray through the image point (px, py) in pixels, in the camera frame; none where a
  // corner around it has no inverse (beyond a fisheye's field).
  std::optional<Eigen::Vector3d> at(double px, double py) const;
  std::uint32_t width() const { return width_; }
  std::uint32_t height() const { return height_; }

 private:
  std::uint32_t width_ = 0, height_ = 0;
  std::vector<Eigen::Vector3d> corners_;  // row-major, (width + 1) x (height + 1); NaN: no inverse
};

// Renders the target (black on white, a white margin one spacing wide, grey around) into an
// RGB24 image of camera.width x camera.height; `rays` must be the same camera's.
void render_target(const CalibrationTarget& target, const LensRays& rays, std::vector<std::uint8_t>& rgb);
void render_target(const CalibrationTarget& target, const core::CameraModel& camera, std::vector<std::uint8_t>& rgb);

// The card's painter: the rendering, computed once per format, encoded into each frame.
FramePainter target_painter(CalibrationTarget target, core::CameraModel camera);

// A technician holding the target before the camera for live calibration: still for hold_s
// at a pose, then moving for move_s to the next; the poses are drawn at random (seeded), each
// with every feature in view.
struct HandheldMotion {
  double hold_s = 1.2, move_s = 0.4;
  unsigned seed = 1;
  double tilt_max_deg = 40;
  int supersample = 1;  // the lattice is then the pixel corners; corners are found as accurately
};
// The target's pose t_s seconds into the motion (t_s >= 0), and whether it is held still then.
struct HandheldPose {
  core::Pose T_camera_target;
  bool still = false;
};
HandheldPose handheld_pose(const CalibrationTarget& target, const core::CameraModel& camera,
                           const HandheldMotion& motion, double t_s);
// The painter: t = 0 is the first frame it paints. A frame of the target in motion is a draft
// (the guide refuses it for its motion, and a real one is blurred): a still one costs nothing
// after its first, a moving one must be cheap, or a slow build's card falls behind the clock.
FramePainter handheld_target_painter(CalibrationTarget target, core::CameraModel camera, HandheldMotion motion);

// A PAL laparoscope-like camera, and targets in front of it for `sim:chessboard` and
// `sim:circles`: about 300 mm away, tilted 25 deg about x and 15 deg about y, centred.
core::CameraModel default_sim_camera(std::uint32_t width, std::uint32_t height);
// A fisheye laparoscope (equidistant model): 120 deg across the width, 155 deg corner to corner.
core::CameraModel default_sim_fisheye(std::uint32_t width, std::uint32_t height);
CalibrationTarget default_sim_chessboard();
CalibrationTarget default_sim_circle_grid();
CalibrationTarget default_sim_charuco();  // 7 x 5 squares of 30 mm, 22-mm markers of DICT_5X5_100

}  // namespace lapnav::sim
