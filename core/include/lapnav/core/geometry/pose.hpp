#pragma once
// A rigid transform T_to_from (docs/architecture.md "Frames, units, time"): p_to = R p_from + t, with t in
// millimetres. Names carry both frames: T_camera_ct = T_camera_field * T_field_ct, and
// inverse(T_field_sensor) is T_sensor_field. Composition and inverse are exact in the group
// (rotation kept unit by renormalising the product), so long chains do not drift.
#include <Eigen/Geometry>

#include "lapnav/core/result.hpp"

namespace lapnav::core {

struct Pose {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation_mm = Eigen::Vector3d::Zero();

  static Pose identity() { return {}; }
  Pose inverse() const;
  Eigen::Vector3d apply(const Eigen::Vector3d& p_from) const { return rotation * p_from + translation_mm; }
  Eigen::Matrix4d matrix() const;
  bool is_finite() const { return rotation.coeffs().allFinite() && translation_mm.allFinite(); }
};

// T_a_c = T_a_b * T_b_c
Pose operator*(const Pose& a_from_b, const Pose& b_from_c);

// From a 4x4 homogeneous matrix (a file, a PLUS sequence). The rotation block must be within
// `orthonormal_tolerance` (max |R^T R - I|) of a rotation with det +1; it is then projected onto
// the nearest rotation. A reflection, a scaled matrix or a bad last row is refused by name.
Result<Pose> pose_from_matrix(const Eigen::Matrix4d& m, double orthonormal_tolerance = 1e-3);

// Distances used by tests and reports: translation in mm, rotation angle in rad.
double translation_distance_mm(const Pose& a, const Pose& b);
double rotation_distance_rad(const Pose& a, const Pose& b);

}  // namespace lapnav::core
