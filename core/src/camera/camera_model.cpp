#include "lapnav/core/camera/camera_model.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace lapnav::core {
namespace {

// The radial factor of (4.4) (rational where k4..k6 are set) and its derivative in r^2.
struct Radial {
  double value, d_dr2;
};

Radial radial_factor(const CameraModel& c, double r2) {
  const double n = 1 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3)), dn = c.k1 + r2 * (2 * c.k2 + 3 * c.k3 * r2);
  const double d = 1 + r2 * (c.k4 + r2 * (c.k5 + r2 * c.k6)), dd = c.k4 + r2 * (2 * c.k5 + 3 * c.k6 * r2);
  return {n / d, (dn * d - n * dd) / (d * d)};
}

// The fisheye model's theta_d(theta) and its derivative.
struct Equidistant {
  double value, d_dtheta;
};

Equidistant equidistant(const CameraModel& c, double t) {
  const double t2 = t * t;
  const double poly = 1 + t2 * (c.k1 + t2 * (c.k2 + t2 * (c.k3 + t2 * c.k4)));
  const double dpoly = t2 * (2 * c.k1 + t2 * (4 * c.k2 + t2 * (6 * c.k3 + t2 * 8 * c.k4)));
  return {t * poly, poly + dpoly};
}

// The fisheye inverse: the ray angle theta in [0, pi/2) whose image radius is rd, by Newton's
// method from theta = rd, refusing where theta_d stops increasing (the model folds).
std::optional<double> fisheye_angle(const CameraModel& c, double rd) {
  double t = std::min(rd, 1.5);
  for (int i = 0; i < 50; ++i) {
    const auto [value, slope] = equidistant(c, t);
    if (std::abs(value - rd) < 1e-14) break;
    if (!(slope > 1e-9)) return std::nullopt;
    t = std::clamp(t - (value - rd) / slope, 0.0, std::numbers::pi / 2);
  }
  const auto [value, slope] = equidistant(c, t);
  if (!(std::abs(value - rd) < 1e-9) || !(slope > 1e-9) || !(t < std::numbers::pi / 2)) return std::nullopt;
  return t;
}

}  // namespace

Eigen::Vector2d CameraModel::distort(const Eigen::Vector2d& u) const {
  if (distortion == DistortionModel::fisheye) {
    const double r = u.norm();
    return r > 0 ? Eigen::Vector2d(equidistant(*this, std::atan(r)).value / r * u) : u;
  }
  const double x = u.x(), y = u.y(), r2 = x * x + y * y;
  const double radial = radial_factor(*this, r2).value;
  return {radial * x + 2 * p1 * x * y + p2 * (r2 + 2 * x * x), radial * y + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

Eigen::Vector2d CameraModel::to_pixel(const Eigen::Vector2d& d) const {
  return {fx * d.x() + skew * d.y() + cx, fy * d.y() + cy};
}

Eigen::Vector2d CameraModel::from_pixel(const Eigen::Vector2d& px) const {
  const double y = (px.y() - cy) / fy;
  return {(px.x() - cx - skew * y) / fx, y};
}

std::optional<Eigen::Vector2d> CameraModel::undistort(const Eigen::Vector2d& d, const Eigen::Vector2d& start) const {
  if (distortion == DistortionModel::fisheye) {
    const double rd = d.norm();
    if (!std::isfinite(rd)) return std::nullopt;
    if (rd == 0) return d;
    const auto theta = fisheye_angle(*this, rd);
    if (!theta) return std::nullopt;
    return Eigen::Vector2d(std::tan(*theta) / rd * d);
  }
  Eigen::Vector2d u = start;  // by default d: distortion is a perturbation of the identity
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector2d f = distort(u) - d;
    if (f.norm() < 1e-14) return u;
    // Jacobian of (4.4), analytic.
    const double x = u.x(), y = u.y(), r2 = x * x + y * y;
    const auto [radial, dradial] = radial_factor(*this, r2);
    Eigen::Matrix2d j;
    j(0, 0) = radial + 2 * x * x * dradial + 2 * p1 * y + 6 * p2 * x;
    j(0, 1) = 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y;
    j(1, 0) = 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y;
    j(1, 1) = radial + 2 * y * y * dradial + 6 * p1 * y + 2 * p2 * x;
    if (std::abs(j.determinant()) < 1e-12) return std::nullopt;  // folded over
    u -= j.inverse() * f;
    if (!u.allFinite()) return std::nullopt;
  }
  return (distort(u) - d).norm() < 1e-9 ? std::optional<Eigen::Vector2d>(u) : std::nullopt;
}

std::optional<Eigen::Vector2d> CameraModel::project(const Eigen::Vector3d& p) const {
  if (!(p.z() > 0)) return std::nullopt;
  return to_pixel(distort(p.head<2>() / p.z()));
}

}  // namespace lapnav::core
