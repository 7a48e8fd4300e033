#pragma once
// Pinhole camera with radial and tangential lens distortion, the thesis' eq. 4.1-4.5:
//   camera point (xc, yc, zc)  ->  Xu = xc / zc, Yu = yc / zc                      (4.3)
//   Xd = (1 + k1 r^2 + k2 r^4 + k3 r^6) Xu + 2 p1 Xu Yu + p2 (r^2 + 2 Xu^2)         (4.4)
//   Yd = (1 + k1 r^2 + k2 r^4 + k3 r^6) Yu + p1 (r^2 + 2 Yu^2) + 2 p2 Xu Yu,  r^2 = Xu^2 + Yu^2
//   u = fx Xd + skew Yd + cx,  v = fy Yd + cy                                        (4.5)
// The thesis' kappa1..kappa5 are k1, k2, p1, p2, k3 here (Bouguet's order, OpenCV's names).
// For wide-angle laparoscopes the radial factor may be OpenCV's rational one,
//   (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6);  k4 = k5 = k6 = 0 is (4.4).
// For fisheye laparoscopes beyond about 120 deg, the equidistant model of Kannala and Brandt
// (OpenCV's cv::fisheye), which maps the ray's angle instead of its tangent:
//   theta = atan(r),  theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8),
//   (Xd, Yd) = (theta_d / r) (Xu, Yu);  no tangential terms (p1 = p2 = k5 = k6 = 0).
// Pixel coordinates put the centre of pixel (0, 0) at (0, 0), as OpenCV does.
#include <Eigen/Core>
#include <cstdint>
#include <optional>

namespace lapnav::core {

enum class DistortionModel {
  radial_tangential,  // (4.4), rational where k4..k6 are set
  fisheye,            // equidistant: k1..k4 are the coefficients of theta
};

struct CameraModel {
  std::uint32_t width = 0, height = 0;
  double fx = 1, fy = 1, cx = 0, cy = 0, skew = 0;
  DistortionModel distortion = DistortionModel::radial_tangential;
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  double k4 = 0, k5 = 0, k6 = 0;  // the rational model's denominator; fisheye: k4 is theta^8's

  Eigen::Vector2d distort(const Eigen::Vector2d& undistorted) const;  // (4.4) or fisheye
  Eigen::Vector2d to_pixel(const Eigen::Vector2d& distorted) const;   // (4.5)
  Eigen::Vector2d from_pixel(const Eigen::Vector2d& pixel) const;     // (4.5) inverted
  // The undistorted normalised point whose distortion is `distorted` (Newton's method), or
  // nullopt where the model folds over and has no inverse (and, fisheye, where the ray would
  // point 90 deg or more off the axis, which no normalised point represents).
  std::optional<Eigen::Vector2d> undistort(const Eigen::Vector2d& distorted) const {
    return undistort(distorted, distorted);
  }
  // The same from a starting point: the inverse of a nearby point converges in a step or two.
  std::optional<Eigen::Vector2d> undistort(const Eigen::Vector2d& distorted, const Eigen::Vector2d& start) const;
  // A camera-frame point to its pixel; nullopt behind the camera.
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_camera) const;
};

}  // namespace lapnav::core
