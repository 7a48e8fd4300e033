#include "lapnav/core/pipeline/noise_warning.hpp"

#include <algorithm>
#include <cstdio>

namespace lapnav::core {

NoiseWarning::NoiseWarning(std::string_view tool, const NoiseWarningConfig& config) : tool_(tool), config_(config) {}

bool NoiseWarning::update(const FilterNoise& noise, std::string& text) {
  const double ratio = std::max(noise.position_ratio, noise.rotation_ratio);
  on_ = on_ ? ratio >= config_.off_ratio : ratio >= config_.on_ratio;
  text.clear();
  if (!on_) return false;
  char words[160];
  std::snprintf(words, sizeof words, "%s noise %.1fx its specification: metal near the field, or the field's edge?",
                tool_.c_str(), ratio);
  text.append(words);
  return true;
}

}  // namespace lapnav::core
