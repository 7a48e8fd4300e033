#pragma once
// The overlay's camera in GL (thesis eq. 4.16 and sec. 4.5.2): a CT point p goes to
// clip space as  clip = P T_camera_ct p,  T_camera_ct the CT in the camera frame (the
// registration, the tracker's pose and the hand-eye calibration composed; eq. 4.16's
// O_OpenGL axis permutation is folded into P), and P the pinhole of eq. 4.5 without
// distortion (the video layer undistorts the image instead, sec. 4.3.2), in OpenCV's
// conventions: camera x right, y down, z forward; pixel (0, 0)'s centre at u = v = 0. With the
// GL viewport the image's size and its row 0 read back first (render_target.hpp),
//   x_ndc = 2 (u + 1/2) / W - 1,   y_ndc = 1 - 2 (v + 1/2) / H,   w_clip = z,
// so that, for u = fx x/z + skew y/z + cx and v = fy y/z + cy,
//       | 2fx/W  2skew/W  2(cx + 1/2)/W - 1       0       |
//   P = |   0    -2fy/H   1 - 2(cy + 1/2)/H       0       |
//       |   0       0     (f + n)/(f - n)   -2fn/(f - n)  |
//       |   0       0           1                 0       |
// with depth -1 at z = near and +1 at z = far (mm).
#include <Eigen/Core>

#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"

namespace lapnav::render {

// The overlay's clip planes, the same for every layer so that their depths compare: nothing
// nearer the camera centre than 1 mm, nor beyond 10 m, is drawn.
constexpr double overlay_near_mm = 1, overlay_far_mm = 10000;

Eigen::Matrix4d gl_projection(const core::CameraModel& camera, double near_mm, double far_mm);

// P T_camera_ct: the matrix a shader takes a CT point (LPS mm) through.
Eigen::Matrix4d gl_ct_to_clip(const core::CameraModel& camera, const core::Pose& T_camera_ct, double near_mm,
                              double far_mm);

}  // namespace lapnav::render
