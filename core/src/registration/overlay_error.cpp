#include "lapnav/core/registration/overlay_error.hpp"

#include <algorithm>

namespace lapnav::core::registration {

Result<OverlayError> overlay_error(const CameraModel& lens, const Pose& T_camera_ct, const Eigen::Vector2d& pixel,
                                   const Eigen::Vector3d& p_ct) {
  if (!pixel.allFinite() || !p_ct.allFinite() || !T_camera_ct.is_finite())
    return invalid("the overlay error needs a finite pixel, point and camera pose");
  const auto xu = lens.undistort(lens.from_pixel(pixel));
  if (!xu) return invalid("the lens has no inverse at this pixel: it lies where the model folds over");
  const Pose T_ct_camera = T_camera_ct.inverse();
  const Eigen::Vector3d centre = T_ct_camera.translation_mm;
  const Eigen::Vector3d direction = (T_ct_camera.rotation * xu->homogeneous()).normalized();
  const double along = std::max(0.0, (p_ct - centre).dot(direction));
  const Eigen::Vector3d closest = centre + along * direction;
  return OverlayError{(p_ct - closest).norm(), closest};
}

}  // namespace lapnav::core::registration
