#include "lapnav/record/software_version.hpp"

namespace lapnav::record {

const std::string& software_version() {
  static const std::string v = std::string("lapnav ") + LAPNAV_VERSION + " (" + LAPNAV_COMMIT + ")";
  return v;
}

}  // namespace lapnav::record
