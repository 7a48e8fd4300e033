#pragma once
// The software that wrote a recording: "lapnav VERSION (COMMIT)", the commit as git described the
// source tree when the build was configured.
#include <string>

namespace lapnav::record {

const std::string& software_version();

}  // namespace lapnav::record
