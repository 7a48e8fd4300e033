#include "lapnav/core/geometry/pose.hpp"

#include <cmath>
#include <string>

#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::core {

Pose Pose::inverse() const {
  const Eigen::Quaterniond r_inv = rotation.conjugate();
  return {r_inv, -(r_inv * translation_mm)};
}

Eigen::Matrix4d Pose::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation.toRotationMatrix();
  m.topRightCorner<3, 1>() = translation_mm;
  return m;
}

Pose operator*(const Pose& a, const Pose& b) {
  return {(a.rotation * b.rotation).normalized(), a.rotation * b.translation_mm + a.translation_mm};
}

Result<Pose> pose_from_matrix(const Eigen::Matrix4d& m, double tol) {
  if (!m.allFinite()) return invalid("transform matrix has a non-finite element");
  if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
    return invalid("transform matrix: last row must be 0 0 0 1");
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  if (r.determinant() <= 0) return invalid("transform matrix: rotation block is a reflection (det <= 0)");
  const double off = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (off > tol) {
    std::string msg = "transform matrix: rotation block is not orthonormal (max |R^T R - I| = ";
    msg += std::to_string(off);
    msg += ")";
    return invalid(std::move(msg));
  }
  return Pose{canonical(Eigen::Quaterniond(nearest_rotation(r)).normalized()), m.topRightCorner<3, 1>()};
}

double translation_distance_mm(const Pose& a, const Pose& b) { return (a.translation_mm - b.translation_mm).norm(); }

double rotation_distance_rad(const Pose& a, const Pose& b) { return angle_between(a.rotation, b.rotation); }

}  // namespace lapnav::core
