#include "lapnav/core/calib/camera_calibration.hpp"
#include "lapnav/core/sentence.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/version.hpp>

#include "lapnav/core/calib/opencv_conversions.hpp"
#include "lapnav/core/check.hpp"
#include "lens_fit.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace lapnav::core::calib {
namespace {

Status check_views(const std::vector<TargetView>& views) {
  if (views.size() < 3)
    return Error{ErrorKind::ill_conditioned,
                 "calibration needs at least 3 views of the pattern, got " + std::to_string(views.size())};
  for (const auto& v : views) {
    if (v.image_px.size() != v.target_mm.size() || v.image_px.size() < 4)
      return invalid(v.name + ": needs 4 or more features, each with its target point");
    for (std::size_t i = 0; i < v.image_px.size(); ++i)
      if (!v.image_px[i].allFinite() || !v.target_mm[i].allFinite() || v.target_mm[i].z() != 0)
        return invalid(v.name + ": feature " + std::to_string(i) +
                       " is not a finite point on the target plane (z = 0)");
  }
  return {};
}

void add_warnings(CameraCalibration& c, std::size_t views, const CameraCalibrationOptions& o) {
  if (views < o.recommended_views)
    c.warnings.push_back(std::to_string(views) + " views: " + std::to_string(o.recommended_views) +
                         " or more, tilted in different directions, pin the parameters down");
  if (c.coverage_fraction < o.min_coverage)
    c.warnings.push_back(
        sentence("poor coverage: features in %.0f %% of the image's cells; move the pattern into the corners, "
                 "where the distortion is strongest",
                 100 * c.coverage_fraction));
  if (*std::max_element(c.view_tilt_deg.begin(), c.view_tilt_deg.end()) < o.min_tilt_deg)
    c.warnings.push_back(
        sentence("too little tilt: no view is tilted %.0f deg or more; the focal length is then "
                 "confounded with the distance",
                 o.min_tilt_deg));
  std::vector<double> sorted = c.view_rms_px;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
  const double median = sorted[sorted.size() / 2];
  for (std::size_t i = 0; i < c.view_rms_px.size(); ++i)
    if (c.view_rms_px[i] > o.outlier_view_factor * median && c.view_rms_px[i] > 0.5)
      c.warnings.push_back(c.view_names[i] +
                           sentence(": %.2f px RMS, %.1f times the median view; remove it or check its "
                                    "detection",
                                    c.view_rms_px[i], c.view_rms_px[i] / median));
  if (const int folds = points_without_undistortion(c.camera, c.coverage, c.coverage_cols, c.coverage_rows); folds > 0)
    c.warnings.push_back(std::to_string(folds) +
                         " points of the image where the pattern was seen have no undistortion: the "
                         "fitted lens folds over; use the standard model or more views");
  for (const auto& p : c.parameters)
    if ((p.name == "fx" || p.name == "fy") && p.sd > 0.01 * p.value)
      c.warnings.push_back(p.name + sentence(" is uncertain by %.1f %%; add views", 100 * p.sd / p.value));
}

}  // namespace

int points_without_undistortion(const CameraModel& cam, const std::vector<int>& coverage, int cols, int rows) {
  int folds = 0;
  for (int v = 0; v < 4 * rows; ++v)
    for (int u = 0; u < 4 * cols; ++u) {
      if (coverage[static_cast<std::size_t>((v / 4) * cols + u / 4)] == 0) continue;
      const Eigen::Vector2d px((u + 0.5) * cam.width / (4.0 * cols), (v + 0.5) * cam.height / (4.0 * rows));
      folds += cam.undistort(cam.from_pixel(px)) ? 0 : 1;
    }
  return folds;
}

const ParameterEstimate& CameraCalibration::parameter(const std::string& name) const {
  for (const auto& p : parameters)
    if (p.name == name) return p;
  core::check_failed("a known parameter", "no calibration parameter " + name, __FILE__, __LINE__);
}

namespace {

// cv::calibrateCamera, for the standard and rational models.
Result<LensFit> fit_pinhole(const ObjectPoints& object, const ImagePoints& image, cv::Size size, LensModel model) {
  std::vector<std::vector<cv::Point3f>> object_f(object.size());
  std::vector<std::vector<cv::Point2f>> image_f(image.size());
  for (std::size_t v = 0; v < object.size(); ++v) {
    for (const auto& p : object[v]) object_f[v].emplace_back(p);
    for (const auto& p : image[v]) image_f[v].emplace_back(p);
  }
  cv::Mat k, dist, sd_intrinsics, sd_extrinsics, per_view;
  std::vector<cv::Mat> rvecs, tvecs;
  LensFit fit;
  try {
    fit.rms_px = cv::calibrateCamera(object_f, image_f, size, k, dist, rvecs, tvecs, sd_intrinsics, sd_extrinsics,
                                     per_view, model == LensModel::rational ? cv::CALIB_RATIONAL_MODEL : 0,
                                     {cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12});
  } catch (const cv::Exception& e) {
    return Error{ErrorKind::ill_conditioned, std::string("the views do not determine a camera: ") + e.what()};
  }
  if (!std::isfinite(fit.rms_px) || !cv::checkRange(k) || !cv::checkRange(dist))
    return Error{ErrorKind::ill_conditioned, "the views do not determine a camera (the fit did not converge)"};
  fit.k = cv::Matx33d(k);
  dist.reshape(1, 1).copyTo(fit.distortion);
  fit.distortion.resize(model == LensModel::rational ? 8 : 5);
  for (std::size_t v = 0; v < object.size(); ++v) {
    fit.rvecs.emplace_back(rvecs[v]), fit.tvecs.emplace_back(tvecs[v]);
    fit.view_rms_px.push_back(per_view.at<double>(static_cast<int>(v)));
  }
  // OpenCV before 4.7 divides the squared residuals by the number of points less the number of
  // parameters, where each point has two residuals (opencv/opencv#19803, fixed by #22992): its
  // standard deviations come out about sqrt(2) too large. Rescaled to the unbiased estimate.
  const std::size_t n_intrinsics = 4 + fit.distortion.size();
  double sd_scale = 1;
#if CV_VERSION_MAJOR < 4 || (CV_VERSION_MAJOR == 4 && CV_VERSION_MINOR < 7)
  std::size_t points = 0;
  for (const auto& v : object) points += v.size();
  const double free = static_cast<double>(6 * object.size() + n_intrinsics);
  sd_scale = std::sqrt((static_cast<double>(points) - free) / (2.0 * static_cast<double>(points) - free));
#endif
  for (std::size_t i = 0; i < n_intrinsics; ++i)
    fit.intrinsics_sd.push_back(sd_scale * sd_intrinsics.at<double>(static_cast<int>(i)));
  return fit;
}

std::vector<std::string> parameter_names(LensModel model) {
  switch (model) {
    case LensModel::standard: return {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};
    case LensModel::rational: return {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"};
    case LensModel::fisheye: return {"fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"};
  }
  return {};
}

}  // namespace

Result<CameraCalibration> calibrate_camera(const std::vector<TargetView>& views, std::uint32_t width,
                                           std::uint32_t height, const CameraCalibrationOptions& o) {
  if (auto s = check_views(views); !s) return s.error();
  ObjectPoints object(views.size());
  ImagePoints image(views.size());
  for (std::size_t v = 0; v < views.size(); ++v)
    for (std::size_t i = 0; i < views[v].image_px.size(); ++i) {
      const auto& t = views[v].target_mm[i];
      object[v].emplace_back(t.x(), t.y(), 0.0);
      image[v].emplace_back(views[v].image_px[i].x(), views[v].image_px[i].y());
    }
  const cv::Size size(static_cast<int>(width), static_cast<int>(height));
  auto fitted =
      o.model == LensModel::fisheye ? fit_fisheye(object, image, size) : fit_pinhole(object, image, size, o.model);
  if (!fitted) return fitted.error();
  const LensFit& fit = fitted.value();
  if (fit.rms_px > o.max_rms_px)
    return Error{ErrorKind::ill_conditioned,
                 sentence("the views do not fit one camera (%.1f px RMS): check the pattern's size "
                          "and spacing and that every view shows the same pattern",
                          fit.rms_px)};
  CameraCalibration c;
  c.model = o.model;
  c.rms_px = fit.rms_px;
  CameraModel& cam = c.camera;
  cam.width = width, cam.height = height;
  cam.fx = fit.k(0, 0), cam.fy = fit.k(1, 1), cam.cx = fit.k(0, 2), cam.cy = fit.k(1, 2);
  const auto d = [&](std::size_t i) { return i < fit.distortion.size() ? fit.distortion[i] : 0.0; };
  if (o.model == LensModel::fisheye) {
    cam.distortion = DistortionModel::fisheye;
    cam.k1 = d(0), cam.k2 = d(1), cam.k3 = d(2), cam.k4 = d(3);
  } else {
    cam.k1 = d(0), cam.k2 = d(1), cam.p1 = d(2), cam.p2 = d(3), cam.k3 = d(4);
    cam.k4 = d(5), cam.k5 = d(6), cam.k6 = d(7);
  }
  const std::vector<std::string> names = parameter_names(o.model);
  for (std::size_t i = 0; i < names.size(); ++i)
    c.parameters.push_back(
        {names[i], i < 4 ? std::array{cam.fx, cam.fy, cam.cx, cam.cy}[i] : d(i - 4), fit.intrinsics_sd[i]});

  c.coverage_cols = o.coverage_cols, c.coverage_rows = o.coverage_rows;
  c.coverage.assign(static_cast<std::size_t>(o.coverage_cols * o.coverage_rows), 0);
  for (std::size_t v = 0; v < views.size(); ++v) {
    c.view_names.push_back(views[v].name);
    c.view_rms_px.push_back(fit.view_rms_px[v]);
    c.T_camera_target.push_back(pose_from_rodrigues(fit.rvecs[v], fit.tvecs[v]));
    const Eigen::Vector3d normal = c.T_camera_target.back().rotation * Eigen::Vector3d::UnitZ();
    c.view_tilt_deg.push_back(std::acos(std::min(1.0, std::abs(normal.z()))) * 180 / std::numbers::pi);
    for (const auto& p : views[v].image_px) {
      const int cx = std::clamp(static_cast<int>(p.x() / width * o.coverage_cols), 0, o.coverage_cols - 1);
      const int cy = std::clamp(static_cast<int>(p.y() / height * o.coverage_rows), 0, o.coverage_rows - 1);
      ++c.coverage[static_cast<std::size_t>(cy * o.coverage_cols + cx)];
    }
  }
  c.coverage_fraction =
      static_cast<double>(std::count_if(c.coverage.begin(), c.coverage.end(), [](int n) { return n > 0; })) /
      static_cast<double>(c.coverage.size());
  add_warnings(c, views.size(), o);
  return c;
}

}  // namespace lapnav::core::calib
