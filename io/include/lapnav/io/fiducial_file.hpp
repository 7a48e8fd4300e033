#pragma once
// Fiducial and target lists (docs/formats.md "Point lists"): CSV with the header
// `name,x_mm,y_mm,z_mm`, one point per row, in the list's frame (CT: LPS millimetres; tracker:
// the field), read by CsvReader. A malformed row, a non-finite coordinate, a repeated name or an
// empty list is refused as FILE:LINE: column 'NAME': what was wrong.
#include <string>
#include <vector>

#include "lapnav/core/registration/point_registration.hpp"

namespace lapnav::io {

core::Result<std::vector<core::registration::Fiducial>> read_fiducials(const std::string& path);
core::Status write_fiducials(const std::string& path, const std::vector<core::registration::Fiducial>& points);

}  // namespace lapnav::io
