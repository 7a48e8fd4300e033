#include <opencv2/calib3d.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>

#include "lens_fit.hpp"

namespace lapnav::core::calib {

Result<LensFit> fit_fisheye(const ObjectPoints& object, const ImagePoints& image, cv::Size size) {
  cv::Mat k, d;
  std::vector<cv::Mat> rvecs, tvecs;
  try {
    cv::fisheye::calibrate(object, image, size, k, d, rvecs, tvecs,
                           cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW,
                           {cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12});
  } catch (const cv::Exception& e) {
    return Error{ErrorKind::ill_conditioned, std::string("the views do not determine a fisheye camera: ") + e.what()};
  }
  if (!cv::checkRange(k) || !cv::checkRange(d))
    return Error{ErrorKind::ill_conditioned, "the views do not determine a fisheye camera (the fit did not converge)"};
  LensFit fit;
  fit.k = cv::Matx33d(k);
  d.reshape(1, 1).copyTo(fit.distortion);
  // Normal equations over fx fy cx cy k1..k4 (shared) and 6 pose terms per view; the skew is fixed.
  constexpr int kShared = 8;
  const int n_params = kShared + 6 * static_cast<int>(object.size());
  Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(n_params, n_params);
  double sum2 = 0;
  std::size_t points = 0;
  for (std::size_t v = 0; v < object.size(); ++v) {
    std::vector<cv::Point2d> projected;
    cv::Mat jacobian;  // 2N x 15: f(2) c(2) k(4) om(3) T(3) alpha(1)
    cv::fisheye::projectPoints(object[v], projected, rvecs[v], tvecs[v], k, d, 0, jacobian);
    fit.rvecs.emplace_back(rvecs[v]), fit.tvecs.emplace_back(tvecs[v]);
    double view2 = 0;
    for (std::size_t i = 0; i < projected.size(); ++i) view2 += std::pow(cv::norm(projected[i] - image[v][i]), 2);
    fit.view_rms_px.push_back(std::sqrt(view2 / static_cast<double>(projected.size())));
    sum2 += view2, points += projected.size();
    Eigen::MatrixXd j = Eigen::MatrixXd::Zero(jacobian.rows, n_params);
    const int pose = kShared + 6 * static_cast<int>(v);
    for (int r = 0; r < jacobian.rows; ++r) {
      for (int c = 0; c < kShared; ++c) j(r, c) = jacobian.at<double>(r, c);
      for (int c = 0; c < 6; ++c) j(r, pose + c) = jacobian.at<double>(r, kShared + c);
    }
    normal.noalias() += j.transpose() * j;
  }
  fit.rms_px = std::sqrt(sum2 / static_cast<double>(points));
  const double dof = 2.0 * static_cast<double>(points) - n_params;
  // Scaled to a unit diagonal first: pixels, distortion terms and millimetres differ by orders
  // of magnitude, and only the scaled matrix's condition says whether they are confounded.
  const Eigen::VectorXd scale = normal.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(scale.asDiagonal() * normal * scale.asDiagonal());
  if (dof <= 0 || ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-12))
    return Error{ErrorKind::ill_conditioned,
                 "the views do not determine a fisheye camera (its parameters are confounded)"};
  const Eigen::MatrixXd covariance = scale.asDiagonal() * ldlt.solve(Eigen::MatrixXd::Identity(n_params, n_params)) *
                                     scale.asDiagonal() * (sum2 / dof);
  for (int i = 0; i < kShared; ++i) fit.intrinsics_sd.push_back(std::sqrt(std::max(0.0, covariance(i, i))));
  return fit;
}

}  // namespace lapnav::core::calib
