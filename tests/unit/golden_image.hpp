#pragma once
// Golden-image checks: a rendering compared with tests/golden/NAME.png, reviewed when
// it was made. A pixel differs when a channel is off by more than `tolerance` (llvmpipe's
// rounding varies a little between Mesa versions); the check fails when more than
// `max_differing` of the pixels do. On failure the rendering and an amplified difference image
// are written to golden_out/ in the working directory, and the message says where.
// LAPNAV_UPDATE_GOLDEN=1 writes the rendering as the new golden image instead: look at it before
// committing it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "lapnav/io/png.hpp"

namespace lapnav::testing {

inline ::testing::AssertionResult matches_golden(const std::string& name, std::uint32_t width, std::uint32_t height,
                                                 const std::vector<std::uint8_t>& rgba, int tolerance = 8,
                                                 double max_differing = 0.002) {
  std::vector<std::uint8_t> rgb(std::size_t{width} * height * 3);
  for (std::size_t p = 0; p < std::size_t{width} * height; ++p) std::copy_n(&rgba[4 * p], 3, &rgb[3 * p]);
  const std::string golden = std::string(LAPNAV_SOURCE_DIR) + "/tests/golden/" + name + ".png";
  if (const char* update = std::getenv("LAPNAV_UPDATE_GOLDEN"); update && std::string(update) == "1") {
    const auto written = io::write_png_rgb(golden, width, height, rgb);
    return written ? ::testing::AssertionFailure() << "wrote " << golden << " (LAPNAV_UPDATE_GOLDEN=1): review it"
                   : ::testing::AssertionFailure() << written.error().message;
  }
  const auto expected = io::read_png_rgb(golden);
  if (!expected) return ::testing::AssertionFailure() << expected.error().message;
  if (expected.value().width != width || expected.value().height != height)
    return ::testing::AssertionFailure() << golden << " is " << expected.value().width << "x" << expected.value().height
                                         << ", the rendering " << width << "x" << height;
  std::vector<std::uint8_t> diff(rgb.size());
  std::size_t differing = 0;
  int worst = 0;
  for (std::size_t p = 0; p < std::size_t{width} * height; ++p) {
    int off = 0;
    for (std::size_t c = 0; c < 3; ++c) {
      const int d = std::abs(int{rgb[3 * p + c]} - int{expected.value().rgb[3 * p + c]});
      off = std::max(off, d);
      diff[3 * p + c] = static_cast<std::uint8_t>(std::min(255, 8 * d));
    }
    worst = std::max(worst, off);
    differing += off > tolerance;
  }
  const double fraction = static_cast<double>(differing) / (static_cast<double>(width) * height);
  if (fraction <= max_differing) return ::testing::AssertionSuccess();
  const std::filesystem::path out = std::filesystem::absolute("golden_out");
  std::filesystem::create_directories(out);
  (void)io::write_png_rgb((out / (name + ".actual.png")).string(), width, height, rgb);
  (void)io::write_png_rgb((out / (name + ".diff.png")).string(), width, height, diff);
  return ::testing::AssertionFailure() << name << ": " << differing << " pixels (" << 100 * fraction
                                       << " %) differ by more than " << tolerance << ", up to " << worst << "; see "
                                       << (out / (name + ".actual.png")).string() << " and "
                                       << (out / (name + ".diff.png")).string();
}

}  // namespace lapnav::testing
