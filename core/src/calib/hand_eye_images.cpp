#include "lapnav/core/calib/hand_eye_images.hpp"

#include <cmath>
#include <numbers>

#include "lapnav/core/calib/least_squares.hpp"
#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::core::calib {
namespace {

constexpr double kDeg = std::numbers::pi / 180;
using Vec6 = Eigen::Matrix<double, 6, 1>;

// A reading turned by d.head (in its "to" frame) and moved by d.tail.
Pose perturb(const Pose& p, const Vec6& d) {
  return {(so3_exp(d.head<3>()) * p.rotation).normalized(), p.translation_mm + d.tail<3>()};
}

struct State {
  Pose x, y;
  std::vector<Vec6> tracker_error;
};

}  // namespace

Result<ImageRefinedHandEye> refine_hand_eye_on_images(const std::vector<HandEyeImageStation>& s,
                                                      const CameraModel& lens, const Pose& x0, const Pose& y0,
                                                      const HandEyeImageNoise& noise) {
  for (double v : {noise.pixel_sd, noise.tracker_mm, noise.tracker_deg})
    if (!(v > 0) || !std::isfinite(v))
      return invalid("the image refinement's noise model needs positive, finite standard deviations");
  if (s.size() < 3) return Error{ErrorKind::ill_conditioned, "the image refinement needs 3 or more stations"};
  Eigen::Index rows = 0;
  for (const auto& st : s) {
    if (st.image_px.size() != st.target_mm.size() || st.image_px.size() < 4)
      return invalid("each station needs 4 or more features, each with its target point");
    rows += 2 * static_cast<Eigen::Index>(st.image_px.size()) + 6;
  }
  Vec6 tracker_sd;
  tracker_sd << Eigen::Vector3d::Constant(noise.tracker_deg * kDeg), Eigen::Vector3d::Constant(noise.tracker_mm);
  const auto residual = [&](const State& q) {
    Eigen::VectorXd r(rows);
    Eigen::Index k = 0;
    const Pose x_inv = q.x.inverse();
    for (std::size_t i = 0; i < s.size(); ++i) {
      const Pose e = x_inv * perturb(s[i].T_field_sensor, q.tracker_error[i]).inverse() * q.y;  // T_camera_target
      for (std::size_t j = 0; j < s[i].image_px.size(); ++j) {
        // Behind the camera: a large residual, so the optimiser turns back.
        const Eigen::Vector2d px = lens.project(e.apply(s[i].target_mm[j])).value_or(Eigen::Vector2d::Constant(1e6));
        r.segment<2>(k) = (px - s[i].image_px[j]) / noise.pixel_sd;
        k += 2;
      }
      r.segment<6>(k) = q.tracker_error[i].cwiseQuotient(tracker_sd);
      k += 6;
    }
    return r;
  };
  const auto retract = [&](const State& q, const Eigen::VectorXd& d) {
    State out{perturb(q.x, d.head<6>()), perturb(q.y, d.segment<6>(6)), q.tracker_error};
    for (std::size_t i = 0; i < s.size(); ++i)
      out.tracker_error[i] += d.segment<6>(12 + 6 * static_cast<Eigen::Index>(i));
    return out;
  };
  const Eigen::Index dims = 12 + 6 * static_cast<Eigen::Index>(s.size());
  Eigen::VectorXd h(dims);
  for (Eigen::Index k = 0; k < dims; k += 6)
    h.segment<6>(k) << Eigen::Vector3d::Constant(1e-7), Eigen::Vector3d::Constant(1e-5);
  State start{x0, y0, std::vector<Vec6>(s.size(), Vec6::Zero())};
  const State fit = levenberg_marquardt(start, h, residual, retract, 50, 1e-12);
  if (!fit.x.is_finite() || !fit.y.is_finite())
    return Error{ErrorKind::ill_conditioned, "the image refinement did not converge to a finite result"};
  const Eigen::MatrixXd j = numeric_jacobian(fit, h, residual, retract, rows);
  const Eigen::MatrixXd normal = j.transpose() * j;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(normal);
  if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-15))
    return Error{ErrorKind::ill_conditioned,
                 "the stations do not determine the camera on its sensor (the image fit is singular)"};
  // The covariance of X's six coordinates: the top-left block of the normal matrix's inverse.
  const Eigen::MatrixXd cov_x = ldlt.solve(Eigen::MatrixXd::Identity(dims, dims)).topLeftCorner(6, 6);
  ImageRefinedHandEye out;
  out.T_sensor_camera = fit.x, out.T_field_target = fit.y;
  out.rotation_sd_deg = std::sqrt(cov_x.topLeftCorner<3, 3>().trace()) / kDeg;
  out.translation_sd_mm = cov_x.bottomRightCorner<3, 3>().diagonal().cwiseSqrt();
  const Eigen::VectorXd r = residual(fit);
  double pixels2 = 0, correction2 = 0;
  Eigen::Index k = 0, features = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto n = 2 * static_cast<Eigen::Index>(s[i].image_px.size());
    pixels2 += r.segment(k, n).squaredNorm() * noise.pixel_sd * noise.pixel_sd;
    correction2 += fit.tracker_error[i].tail<3>().squaredNorm();
    k += n + 6, features += n / 2;
  }
  out.reprojection_rms_px = std::sqrt(pixels2 / static_cast<double>(features));
  out.tracker_correction_rms_mm = std::sqrt(correction2 / static_cast<double>(s.size()));
  return out;
}

}  // namespace lapnav::core::calib
