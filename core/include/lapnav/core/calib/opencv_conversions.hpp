#pragma once
// lapnav's lens and poses in OpenCV's terms, in one place: the camera matrix and distortion
// vector of a CameraModel (OpenCV's order k1 k2 p1 p2 k3 k4 k5 k6, or for cv::fisheye
// k1 k2 k3 k4), and a pose from OpenCV's
// Rodrigues vector and translation.
#include <Eigen/Core>  // before OpenCV's Eigen bridge, which needs it
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include <vector>

#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"

namespace lapnav::core::calib {

inline cv::Matx33d camera_matrix(const CameraModel& c) { return {c.fx, c.skew, c.cx, 0, c.fy, c.cy, 0, 0, 1}; }

inline std::vector<double> distortion_vector(const CameraModel& c) {
  if (c.distortion == DistortionModel::fisheye) return {c.k1, c.k2, c.k3, c.k4};
  return {c.k1, c.k2, c.p1, c.p2, c.k3, c.k4, c.k5, c.k6};
}

inline Pose pose_from_rodrigues(const cv::Vec3d& rvec, const cv::Vec3d& tvec) {
  cv::Matx33d r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d m;
  cv::cv2eigen(r, m);
  return {Eigen::Quaterniond(m).normalized(), Eigen::Vector3d(tvec[0], tvec[1], tvec[2])};
}

}  // namespace lapnav::core::calib
