#include "lapnav/core/calib/target_detection.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "lapnav/core/calib/charuco.hpp"
#include "lapnav/core/calib/opencv_conversions.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace lapnav::core::calib {

Result<Detection> detect_pattern(const cv::Mat& grey, const Pattern& pattern, const DetectionOptions& options) {
  if (grey.empty() || grey.type() != CV_8UC1) return invalid("detection needs an 8-bit grey image");
  if (pattern.kind == PatternKind::charuco) return detect_charuco(grey, pattern);
  const cv::Size size(pattern.cols, pattern.rows);
  std::vector<cv::Point2f> found;
  Detection d;
  if (pattern.kind == PatternKind::chessboard) {
    if (!cv::findChessboardCorners(grey, size, found, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
      return Error{ErrorKind::not_found,
                   "no " + describe(pattern) + " chessboard in view (all inner corners must be visible)"};
    // The median distance between neighbouring corners: the square as imaged.
    const auto square_px = [&] {
      std::vector<double> steps;
      for (int j = 0; j < pattern.rows; ++j)
        for (int i = 1; i < pattern.cols; ++i) {
          const auto k = static_cast<std::size_t>(j * pattern.cols + i);
          steps.push_back(cv::norm(found[k] - found[k - 1]));
        }
      std::nth_element(steps.begin(), steps.begin() + static_cast<long>(steps.size() / 2), steps.end());
      return steps[steps.size() / 2];
    };
    const int w = options.subpixel_window > 0 ? options.subpixel_window
                                              : std::clamp(static_cast<int>(std::lround(0.25 * square_px())), 2, 20);
    cv::cornerSubPix(grey, found, {w, w}, {-1, -1}, {cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4});
    const double width = cv::estimateChessboardSharpness(grey, size, found)[0];
    const double square = square_px();
    d.edge_width_px = width;
    d.square_px = square;
    if (!(width <= options.max_edge_fraction * square)) {
      char s[200];
      std::snprintf(s, sizeof s, "blurred: edges %.1f px wide, %.2f of a %.0f-px square (the limit is %.2f)", width,
                    width / square, square, options.max_edge_fraction);
      return invalid(s);
    }
  } else if (!cv::findCirclesGrid(grey, size, found, cv::CALIB_CB_ASYMMETRIC_GRID)) {
    return Error{ErrorKind::not_found,
                 "no " + describe(pattern) + " circle grid in view (every circle must be visible)"};
  }
  for (const auto& p : found) {
    d.ids.push_back(static_cast<int>(d.image_px.size()));
    d.image_px.emplace_back(p.x, p.y);
  }
  return d;
}

std::vector<Eigen::Vector3d> target_points_mm(const Pattern& pattern, const Detection& detection) {
  const auto all = pattern_points_mm(pattern);
  std::vector<Eigen::Vector3d> out;
  for (const int id : detection.ids) out.push_back(all[static_cast<std::size_t>(id)]);
  return out;
}

Result<TargetPose> target_pose(const CameraModel& lens, const std::vector<Eigen::Vector2d>& image_px,
                               const std::vector<Eigen::Vector3d>& target_mm) {
  if (image_px.size() != target_mm.size() || image_px.size() < 4)
    return invalid("a target pose needs 4 or more features, each with its target point");
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  const bool fisheye = lens.distortion == DistortionModel::fisheye;
  for (std::size_t i = 0; i < image_px.size(); ++i) {
    object.emplace_back(target_mm[i].x(), target_mm[i].y(), target_mm[i].z());
    if (!fisheye) {
      image.emplace_back(image_px[i].x(), image_px[i].y());
      continue;
    }
    // solvePnP knows only (4.4): a fisheye's features are undistorted to the pinhole first.
    const auto u = lens.undistort(lens.from_pixel(image_px[i]));
    if (!u) return invalid("feature " + std::to_string(i) + " lies where the lens has no inverse");
    const Eigen::Vector2d p = lens.to_pixel(*u);
    image.emplace_back(p.x(), p.y());
  }
  const cv::Matx33d k = camera_matrix(lens);
  const std::vector<double> d = fisheye ? std::vector<double>{} : distortion_vector(lens);
  cv::Vec3d r, t;
  if (!cv::solvePnP(object, image, k, d, r, t, false, cv::SOLVEPNP_IPPE) ||
      !cv::solvePnP(object, image, k, d, r, t, true))
    return Error{ErrorKind::ill_conditioned, "the target's pose cannot be found from these features"};
  const Pose pose = pose_from_rodrigues(r, t);
  double sum2 = 0;
  for (std::size_t i = 0; i < image_px.size(); ++i) {
    const auto projected = lens.project(pose.apply(target_mm[i]));
    if (!projected) return Error{ErrorKind::ill_conditioned, "the target's pose puts a feature behind the camera"};
    sum2 += (*projected - image_px[i]).squaredNorm();
  }
  return TargetPose{pose, std::sqrt(sum2 / static_cast<double>(image_px.size()))};
}

}  // namespace lapnav::core::calib
