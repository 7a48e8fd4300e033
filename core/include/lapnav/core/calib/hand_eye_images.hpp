#pragma once
// Hand-eye refinement on the target's reprojection error directly: instead of the
// closures of camera poses from solvePnP (hand_eye.hpp), whose depth is far less certain than
// their lateral position, the detected features themselves. Maximum likelihood over X =
// T_sensor_camera, Y = T_field_target and each station's tracker error d_i, for features seen
// with Gaussian pixel noise and tracker readings with Gaussian noise:
//   minimise  sum_ij |pi(X^-1 (N_i + d_i)^-1 Y p_j) - u_ij|^2 / s_px^2  +  sum_i |d_i / s_tracker|^2
// (thesis eq. 4.9: T_field_target = N_i X E_i, with E_i read through the lens), by
// Levenberg-Marquardt from a closed-form or closure-refined start. The uncertainty of X is the
// inverse of the Gauss-Newton normal matrix at the optimum, marginalised over Y and the d_i.
#include <vector>

#include "lapnav/core/calib/hand_eye.hpp"
#include "lapnav/core/camera/camera_model.hpp"

namespace lapnav::core::calib {

struct HandEyeImageStation {
  Pose T_field_sensor;
  std::vector<Eigen::Vector2d> image_px;   // the target's detected features
  std::vector<Eigen::Vector3d> target_mm;  // the same features on the target
};

struct HandEyeImageNoise {
  double pixel_sd = 0.2;  // a feature's detection, per axis
  double tracker_mm = 0.3, tracker_deg = 0.15;
};

struct ImageRefinedHandEye {
  Pose T_sensor_camera, T_field_target;
  double reprojection_rms_px = 0;        // of every feature, after refinement
  double tracker_correction_rms_mm = 0;  // how far the fit moved the readings (compare with the noise)
  double rotation_sd_deg = 0;            // one sd, RMS over the three axes' angles
  Eigen::Vector3d translation_sd_mm = Eigen::Vector3d::Zero();
};

Result<ImageRefinedHandEye> refine_hand_eye_on_images(const std::vector<HandEyeImageStation>& stations,
                                                      const CameraModel& lens, const Pose& T_sensor_camera,
                                                      const Pose& T_field_target, const HandEyeImageNoise& noise = {});

}  // namespace lapnav::core::calib
