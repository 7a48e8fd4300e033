#pragma once
// Filter settings for `lapnav filter --config FILE` (and, later, the scene's tool list):
//   filter:
//     model: cv | ca
//     responsiveness_hz: 2.0      # core/filter/pose_filter.hpp explains each field
//     ...
//     tools:
//       "0A": {responsiveness_hz: 8.0, five_dof: true}   # per tool, over the defaults above
// Every error names the file, the line and the field.
#include <map>
#include <string>

#include "lapnav/core/filter/pose_filter.hpp"

namespace lapnav::appliance {

struct FilterSettings {
  core::PoseFilterConfig defaults;
  std::map<std::string, core::PoseFilterConfig> tools;
  const core::PoseFilterConfig& for_tool(const std::string& tool) const {
    const auto it = tools.find(tool);
    return it == tools.end() ? defaults : it->second;
  }
};

core::Status load_filter_config(const std::string& path, FilterSettings& out);

}  // namespace lapnav::appliance
