#include "lapnav/core/pipeline/noise_warning.hpp"

#include <algorithm>
#include <cstdio>

namespace lapnav::core {
namespace {
constexpr double kOnRatio = 2.0, kOffRatio = 1.7;
}

NoiseWarning::NoiseWarning(std::string_view tool) : tool_(tool) {}

bool NoiseWarning::update(const FilterNoise& noise, std::string& text) {
  const double ratio = std::max(noise.position_ratio, noise.rotation_ratio);
  on_ = on_ ? ratio >= kOffRatio : ratio >= kOnRatio;
  text.clear();
  if (!on_) return false;
  char words[160];
  std::snprintf(words, sizeof words, "%s noise %.1fx its specification: metal near the field, or the field's edge?",
                tool_.c_str(), ratio);
  text.append(words);
  return true;
}

}  // namespace lapnav::core
