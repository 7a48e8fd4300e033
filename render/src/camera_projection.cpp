#include "lapnav/render/camera_projection.hpp"

namespace lapnav::render {

Eigen::Matrix4d gl_projection(const core::CameraModel& c, double near_mm, double far_mm) {
  const double w = c.width, h = c.height;
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = 2 * c.fx / w;
  p(0, 1) = 2 * c.skew / w;
  p(0, 2) = 2 * (c.cx + 0.5) / w - 1;
  p(1, 1) = -2 * c.fy / h;
  p(1, 2) = 1 - 2 * (c.cy + 0.5) / h;
  p(2, 2) = (far_mm + near_mm) / (far_mm - near_mm);
  p(2, 3) = -2 * far_mm * near_mm / (far_mm - near_mm);
  p(3, 2) = 1;
  return p;
}

Eigen::Matrix4d gl_ct_to_clip(const core::CameraModel& camera, const core::Pose& T_camera_ct, double near_mm,
                              double far_mm) {
  return gl_projection(camera, near_mm, far_mm) * T_camera_ct.matrix();
}

}  // namespace lapnav::render
