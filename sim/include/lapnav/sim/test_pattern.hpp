#pragma once
// Frame content for the simulated capture card:
//   encode_rgb: an RGB24 image into any of the card's layouts (YUYV, UYVY, NV12 as ITU-R
//     BT.601 limited range, chroma averaged over each 2x1 or 2x2 block; RGB24, BGR24; MJPEG,
//     a JPEG at quality 95 through OpenCV). Returns the bytes used.
//   test_pattern_painter: colour bars under a barcode of the frame's sequence number and
//     capture timestamp, so a consumer can measure latency from the picture alone.
//   read_barcode: decodes that barcode from an RGB24 image.
// The barcode: three rows of 32 blocks, one bit each (white 1, black 0), most significant
// first: the sequence number, then the timestamp's high and low 32 bits. A block is width/40
// pixels square, so it survives chroma subsampling and scaling to any of the card's sizes.
#include <linux/videodev2.h>

#include <climits>
#include <cstdint>
#include <optional>
#include <span>

#include "lapnav/sim/sim_capture_card.hpp"

namespace lapnav::sim {

// The nearest byte to v: std::lround(v) clamped to 0..255, halves away from zero, exactly, but
// inline (the library call for every channel of every pixel was a quarter of the simulated
// camera's time). Within 0..255, v - trunc(v) is exact (Sterbenz).
inline std::uint8_t to_byte(double v) {
  if (!(v > 0)) return 0;  // and NaN
  if (v >= 255) return 255;
  const auto whole = static_cast<std::uint8_t>(v);
  return static_cast<std::uint8_t>(whole + (v - whole >= 0.5));
}

// Rows [row_begin, row_end) only (rounded out to whole chroma blocks), or the whole image.
std::size_t encode_rgb(std::span<const std::uint8_t> rgb, const v4l2_pix_format& fmt, std::span<std::uint8_t> out,
                       std::uint32_t row_begin = 0, std::uint32_t row_end = UINT32_MAX);

FramePainter test_pattern_painter();

struct Barcode {
  std::uint32_t sequence;
  std::int64_t t_ns;
};
std::optional<Barcode> read_barcode(std::span<const std::uint8_t> rgb, std::uint32_t width, std::uint32_t height);

}  // namespace lapnav::sim
