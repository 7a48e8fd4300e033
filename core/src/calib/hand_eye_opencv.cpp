#include "lapnav/core/calib/hand_eye_opencv.hpp"

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::core::calib {
namespace {

cv::Mat to_cv(const Eigen::Matrix3d& m) {
  cv::Mat r;
  cv::eigen2cv(m, r);
  return r;
}

cv::Mat to_cv(const Eigen::Vector3d& v) { return (cv::Mat_<double>(3, 1) << v.x(), v.y(), v.z()); }

}  // namespace

std::vector<OpenCVHandEye> opencv_hand_eye(const std::vector<HandEyeStation>& s) {
  std::vector<cv::Mat> rg, tg, rt, tt;
  for (const auto& st : s) {
    rg.push_back(to_cv(st.T_field_sensor.rotation.toRotationMatrix()));
    tg.push_back(to_cv(st.T_field_sensor.translation_mm));
    rt.push_back(to_cv(st.T_camera_target.rotation.toRotationMatrix()));
    tt.push_back(to_cv(st.T_camera_target.translation_mm));
  }
  std::vector<OpenCVHandEye> out;
  const std::pair<const char*, cv::HandEyeCalibrationMethod> methods[] = {
      {"Tsai", cv::CALIB_HAND_EYE_TSAI},
      {"Park", cv::CALIB_HAND_EYE_PARK},
      {"Horaud", cv::CALIB_HAND_EYE_HORAUD},
      {"Andreff", cv::CALIB_HAND_EYE_ANDREFF},
      {"Daniilidis", cv::CALIB_HAND_EYE_DANIILIDIS}};
  for (const auto& [name, method] : methods) {
    cv::Mat r, t;
    cv::calibrateHandEye(rg, tg, rt, tt, r, t, method);
    Eigen::Matrix3d m;
    cv::cv2eigen(r, m);
    out.push_back({name, Pose{Eigen::Quaterniond(nearest_rotation(m)).normalized(),
                              Eigen::Vector3d(t.at<double>(0), t.at<double>(1), t.at<double>(2))}});
  }
  return out;
}

}  // namespace lapnav::core::calib
