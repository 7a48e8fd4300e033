#pragma once
// The overlay's chain, thesis eq. 4.16: CT points into the laparoscope camera's frame,
//   T_camera_ct = inv(T_sensor_camera) * inv(T_field_sensor) * T_field_ct,
// from the tracker's reading of the camera's sensor (T_field_sensor), the hand-eye calibration
// (T_sensor_camera) and the patient's registration (T_field_ct). The unit draws with it and the
// simulator scores with it; nothing else writes the chain out.
#include "lapnav/core/geometry/pose.hpp"

namespace lapnav::core {

// The camera in the tracker's field: the chain's first two links, as OpenIGTLink peers are sent it.
inline Pose field_from_camera(const Pose& T_field_sensor, const Pose& T_sensor_camera) {
  return T_field_sensor * T_sensor_camera;
}

inline Pose camera_from_ct(const Pose& T_field_sensor, const Pose& T_sensor_camera, const Pose& T_field_ct) {
  return field_from_camera(T_field_sensor, T_sensor_camera).inverse() * T_field_ct;
}

}  // namespace lapnav::core
