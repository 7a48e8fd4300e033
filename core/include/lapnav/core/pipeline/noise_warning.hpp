#pragma once
// The HUD's warning that a tool's measurement noise, as the pose filter learns it
// (filter/measurement_noise.hpp), is well above its specification: the sign of a distorted
// field (metal near the field generator or the sensor, the sensor towards the volume's edge)
// that users of EM trackers ask to be told of, as the device's quality value may not show it.
// It comes on at on_ratio times the configured noise (position or rotation) and goes off below
// off_ratio, so that an estimate wandering about one line does not make it flicker.
#include <string>
#include <string_view>

#include "lapnav/core/filter/pose_filter.hpp"

namespace lapnav::core {

struct NoiseWarningConfig {
  double on_ratio = 2.0;
  double off_ratio = 1.7;
};

class NoiseWarning {
 public:
  explicit NoiseWarning(std::string_view tool, const NoiseWarningConfig& config = {});
  // This frame's noise; whether the warning shows. `text` is written in place (no allocation
  // once it has held a warning): the warning's words, or empty.
  bool update(const FilterNoise& noise, std::string& text);
  bool on() const { return on_; }

 private:
  std::string tool_;
  NoiseWarningConfig config_;
  bool on_ = false;
};

}  // namespace lapnav::core
