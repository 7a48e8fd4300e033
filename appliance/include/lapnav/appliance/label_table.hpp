#pragma once
// Label tables in YAML, one entry per structure of a label map:
//   labels:
//     - {value: 1, name: parenchyma, colour: [205, 110, 90], opacity: 0.25}
//     - {value: 2, name: portal vein, colour: [60, 90, 220], opacity: 0.8}
// value 1..65535 (0 is the background) and name non-empty, each unique; colour three sRGB
// bytes; opacity 0..1. Anything else is refused as FILE:LINE: field: what was wrong.
#include <string>

#include "lapnav/core/volume/labels.hpp"

namespace lapnav::appliance {

core::Result<core::LabelTable> read_label_table(const std::string& path);

}  // namespace lapnav::appliance
