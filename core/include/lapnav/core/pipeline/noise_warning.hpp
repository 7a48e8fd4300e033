#pragma once
// The HUD's warning that a tool's measurement noise, as the pose filter learns it
// (filter/measurement_noise.hpp), is well above its specification: the sign of a distorted
// field (metal near the field generator or the sensor, the sensor towards the volume's edge)
// that users of EM trackers ask to be told of, as the device's quality value may not show it.
// It comes on at twice the configured noise (position or rotation: the "factor of two or more"
// metal brings) and goes off below 1.7 times it, so that an estimate wandering about one line
// does not make it flicker.
#include <string>
#include <string_view>

#include "lapnav/core/filter/pose_filter.hpp"

namespace lapnav::core {

class NoiseWarning {
 public:
  explicit NoiseWarning(std::string_view tool);
  // This frame's noise; whether the warning shows. `text` is written in place (no allocation
  // once it has held a warning): the warning's words, or empty.
  bool update(const FilterNoise& noise, std::string& text);
  bool on() const { return on_; }

 private:
  std::string tool_;
  bool on_ = false;
};

}  // namespace lapnav::core
