#include "lapnav/core/geometry/rotation.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace lapnav::core {

Eigen::Quaterniond canonical(const Eigen::Quaterniond& q) { return q.w() < 0 ? Eigen::Quaterniond(-q.coeffs()) : q; }

Eigen::Quaterniond so3_exp(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  if (theta < 1e-8) {  // Taylor terms to O(theta^4): the division below would lose digits
    const double t2 = theta * theta;
    Eigen::Quaterniond q(1.0 - t2 / 8.0, 0, 0, 0);
    q.vec() = phi * (0.5 - t2 / 48.0);
    return q.normalized();
  }
  Eigen::Quaterniond q(std::cos(theta / 2), 0, 0, 0);
  q.vec() = phi * (std::sin(theta / 2) / theta);
  return q;
}

Eigen::Vector3d so3_log(const Eigen::Quaterniond& q_in) {
  const Eigen::Quaterniond q = canonical(q_in);
  const double n = q.vec().norm();
  if (n < 1e-8) return q.vec() * (2.0 / q.w());       // sin(theta/2) ~ theta/2, w ~ 1
  return q.vec() * (2.0 * std::atan2(n, q.w()) / n);  // atan2 stays exact near w = 0 (pi)
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

double angle_between(const Eigen::Quaterniond& q0, const Eigen::Quaterniond& q1) {
  return so3_log(q0.conjugate() * q1).norm();
}

Eigen::Quaterniond slerp(const Eigen::Quaterniond& q0, const Eigen::Quaterniond& q1, double t) {
  return (q0 * so3_exp(t * so3_log(q0.conjugate() * q1))).normalized();
}

Result<Eigen::Quaterniond> average_rotation(std::span<const Eigen::Quaterniond> rotations,
                                            std::span<const double> weights) {
  if (rotations.empty()) return invalid("cannot average an empty set of rotations");
  if (!weights.empty() && weights.size() != rotations.size())
    return invalid("rotation average: one weight per rotation is needed");
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  double total = 0;
  for (std::size_t i = 0; i < rotations.size(); ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    if (!(w > 0) || !std::isfinite(w)) return invalid("rotation average: weights must be positive and finite");
    const Eigen::Vector4d q = rotations[i].normalized().coeffs();
    if (!q.allFinite()) return invalid("rotation average: a rotation is not finite");
    m += w * q * q.transpose();
    total += w;
  }
  m /= total;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(m);  // eigenvalues ascending
  if (eig.eigenvalues()[3] - eig.eigenvalues()[2] < 1e-9)
    return invalid("rotation average is not unique (rotations spread over 180 deg)");
  const Eigen::Vector4d v = eig.eigenvectors().col(3);
  return canonical(Eigen::Quaterniond(v[3], v[0], v[1], v[2]).normalized());
}

Eigen::Quaterniond quaternion_from_euler_zyx(double az, double el, double roll) {
  // q = qz(az) qy(el) qx(roll) multiplied out: half-angle sines and cosines, no division.
  const double cz = std::cos(az / 2), sz = std::sin(az / 2), cy = std::cos(el / 2), sy = std::sin(el / 2),
               cx = std::cos(roll / 2), sx = std::sin(roll / 2);
  return canonical(Eigen::Quaterniond(cz * cy * cx + sz * sy * sx, cz * cy * sx - sz * sy * cx,
                                      cz * sy * cx + sz * cy * sx, sz * cy * cx - cz * sy * sx));
}

Eigen::Vector3d euler_zyx_from_quaternion(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  const double sin_el = std::clamp(-r(2, 0), -1.0, 1.0);
  const double el = std::asin(sin_el);
  if (std::abs(sin_el) > 1.0 - 1e-12) {  // gimbal lock: only az -/+ roll is defined
    return {std::atan2(-r(0, 1), r(1, 1)), el, 0.0};
  }
  return {std::atan2(r(1, 0), r(0, 0)), el, std::atan2(r(2, 1), r(2, 2))};
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& m) {
  Eigen::Matrix3d x = m;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Matrix3d next = 0.5 * (x + x.inverse().transpose());
    const double change = (next - x).cwiseAbs().maxCoeff();
    x = next;
    if (change < 1e-14) break;
  }
  return x;
}

Eigen::Quaterniond swing_about(const Eigen::Quaterniond& q, const Eigen::Vector3d& axis) {
  // The twist is q's projection onto rotations about `axis`: (w, (v.a) a), normalised.
  const Eigen::Vector3d p = q.vec().dot(axis) * axis;
  Eigen::Quaterniond twist(q.w(), p.x(), p.y(), p.z());
  const double n = twist.norm();
  if (n < 1e-12) return canonical(q);  // a half turn about an axis perpendicular to `axis`
  twist.coeffs() /= n;
  return canonical(q * twist.conjugate());
}

}  // namespace lapnav::core
