#pragma once
// The overlay's chain, thesis eq. 4.16: CT points into the laparoscope camera's frame,
//   T_camera_ct = inv(T_sensor_camera) * inv(T_field_sensor) * T_field_ct,
// from the tracker's reading of the camera's sensor (T_field_sensor), the hand-eye calibration
// (T_sensor_camera) and the patient's registration (T_field_ct). The unit draws with it and the
// simulator scores with it; nothing else writes the chain out.
#include "lapnav/core/geometry/pose.hpp"

namespace lapnav::core {

inline Pose camera_from_ct(const Pose& T_field_sensor, const Pose& T_sensor_camera, const Pose& T_field_ct) {
  return T_sensor_camera.inverse() * T_field_sensor.inverse() * T_field_ct;
}

}  // namespace lapnav::core
