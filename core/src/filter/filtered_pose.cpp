#include "lapnav/core/filter/filtered_pose.hpp"

#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::core {

FilteredPose extrapolate(const FilteredPose& s, std::int64_t t_ns) {
  FilteredPose p = s;
  const double dt = static_cast<double>(t_ns - s.t_ns) * 1e-9;
  p.t_ns = t_ns;
  p.predicted = t_ns > s.t_ns;
  p.T_field_sensor.translation_mm += dt * s.velocity_mm_s;
  p.T_field_sensor.rotation =
      canonical((s.T_field_sensor.rotation * so3_exp(dt * s.angular_velocity_rad_s)).normalized());
  return p;
}

}  // namespace lapnav::core
