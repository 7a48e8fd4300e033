#include "lapnav/camera/frame.hpp"

namespace lapnav::camera {

std::string fourcc_name(std::uint32_t f) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) s[static_cast<std::size_t>(i)] = static_cast<char>((f >> (8 * i)) & 0xFF);
  return s;
}

std::uint32_t fourcc_from_name(const std::string& name) {
  if (name.size() != 4) return 0;
  std::uint32_t f = 0;
  for (int i = 0; i < 4; ++i)
    f |= static_cast<std::uint32_t>(static_cast<unsigned char>(name[static_cast<std::size_t>(i)])) << (8 * i);
  return f;
}

}  // namespace lapnav::camera
