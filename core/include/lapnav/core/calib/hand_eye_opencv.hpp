#pragma once
// OpenCV's calibrateHandEye as the baseline (docs/architecture.md "Libraries"), on lapnav's
// stations: gripper = sensor, base = field, so its cam2gripper is T_sensor_camera. It returns
// whatever it computes; it never refuses.
#include <string>
#include <vector>

#include "lapnav/core/calib/hand_eye.hpp"

namespace lapnav::core::calib {

struct OpenCVHandEye {
  std::string method;  // Tsai, Park, Horaud, Andreff, Daniilidis
  Pose T_sensor_camera;
};

// All five of OpenCV's methods on the same stations.
std::vector<OpenCVHandEye> opencv_hand_eye(const std::vector<HandEyeStation>& stations);

}  // namespace lapnav::core::calib
