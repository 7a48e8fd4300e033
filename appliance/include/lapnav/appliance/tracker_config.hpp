#pragma once
// Device files for `lapnav track --config FILE` (config/trackers/*.yaml). Every error names
// the file, the line and the field, and says what was expected.
#include <string>

#include "lapnav/core/result.hpp"
#include "lapnav/emtracker/aurora_tracker.hpp"
#include "lapnav/emtracker/bird_tracker.hpp"

namespace lapnav::appliance {

core::Status load_aurora_config(const std::string& path, emtracker::AuroraConfig& cfg);
core::Status load_bird_config(const std::string& path, emtracker::BirdConfig& cfg);

}  // namespace lapnav::appliance
