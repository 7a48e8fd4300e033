#pragma once
// 8-bit RGB PNG files (libpng's simplified API): captured frames for people and tests.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "lapnav/core/result.hpp"

namespace lapnav::io {

core::Status write_png_rgb(const std::string& path, std::uint32_t width, std::uint32_t height,
                           std::span<const std::uint8_t> rgb);

struct RgbImage {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
};
core::Result<RgbImage> read_png_rgb(const std::string& path);

}  // namespace lapnav::io
