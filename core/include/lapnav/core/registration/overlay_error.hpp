#pragma once
// The overlay error of thesis sec. 4.6.1, eq. 4.17, in millimetres in 3-D: a marker at p_ct is
// seen at pixel u; the ray from the camera's centre through u (undistorted through the lens,
// eq. 4.4 inverted) is taken into CT space by T_ct_camera; the error is the distance from p_ct
// to the ray's closest point pr (eq. 4.17 averages |p - pr| over the markers). The ray is a
// half-line: a point behind the camera is measured to the centre.
#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"

namespace lapnav::core::registration {

struct OverlayError {
  double distance_mm = 0;
  Eigen::Vector3d closest_ct_mm = Eigen::Vector3d::Zero();  // pr
};

// Refused where the lens has no inverse at `pixel` or the inputs are not finite.
Result<OverlayError> overlay_error(const CameraModel& lens, const Pose& T_camera_ct, const Eigen::Vector2d& pixel,
                                   const Eigen::Vector3d& p_ct);

}  // namespace lapnav::core::registration
