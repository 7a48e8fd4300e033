#include "lapnav/sim/test_pattern.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace lapnav::sim {
namespace {

// ITU-R BT.601, limited range (what SMPTE 170M video and OpenCV's YUV conversions use).
void rgb_to_yuv(double r, double g, double b, double& y, double& u, double& v) {
  y = 16 + (65.481 * r + 128.553 * g + 24.966 * b) / 255;
  u = 128 + (-37.797 * r - 74.203 * g + 112.0 * b) / 255;
  v = 128 + (112.0 * r - 93.786 * g - 18.214 * b) / 255;
}

constexpr int kBarcodeRows = 3, kBarcodeBits = 32;

}  // namespace

std::size_t encode_rgb(std::span<const std::uint8_t> rgb, const v4l2_pix_format& fmt, std::span<std::uint8_t> out,
                       std::uint32_t row_begin, std::uint32_t row_end) {
  const std::uint32_t w = fmt.width, h = fmt.height;
  row_end = std::min(row_end, h);
  row_begin &= ~1u;  // whole 2x2 chroma blocks
  auto px = [&](std::uint32_t x, std::uint32_t y, int c) { return static_cast<double>(rgb[(y * w + x) * 3 + c]); };
  switch (fmt.pixelformat) {
    case V4L2_PIX_FMT_RGB24:
    case V4L2_PIX_FMT_BGR24: {
      const bool bgr = fmt.pixelformat == V4L2_PIX_FMT_BGR24;
      for (std::uint32_t y = row_begin; y < row_end; ++y)
        for (std::uint32_t x = 0; x < w; ++x)
          for (int c = 0; c < 3; ++c) out[y * fmt.bytesperline + x * 3 + c] = rgb[(y * w + x) * 3 + (bgr ? 2 - c : c)];
      return fmt.sizeimage;
    }
    case V4L2_PIX_FMT_YUYV:
    case V4L2_PIX_FMT_UYVY: {
      const bool uyvy = fmt.pixelformat == V4L2_PIX_FMT_UYVY;
      for (std::uint32_t y = row_begin; y < row_end; ++y)
        for (std::uint32_t x = 0; x < w; x += 2) {
          double y0, u0, v0, y1, u1, v1;
          rgb_to_yuv(px(x, y, 0), px(x, y, 1), px(x, y, 2), y0, u0, v0);
          rgb_to_yuv(px(x + 1, y, 0), px(x + 1, y, 1), px(x + 1, y, 2), y1, u1, v1);
          std::uint8_t* o = &out[y * fmt.bytesperline + x * 2];
          const std::uint8_t yy0 = to_byte(y0), yy1 = to_byte(y1), u = to_byte((u0 + u1) / 2),
                             v = to_byte((v0 + v1) / 2);
          if (uyvy) {
            o[0] = u, o[1] = yy0, o[2] = v, o[3] = yy1;
          } else {
            o[0] = yy0, o[1] = u, o[2] = yy1, o[3] = v;
          }
        }
      return fmt.sizeimage;
    }
    case V4L2_PIX_FMT_NV12: {
      std::uint8_t* uv = out.data() + static_cast<std::size_t>(fmt.bytesperline) * h;
      for (std::uint32_t y = row_begin; y < row_end; y += 2)  // h is even for every mode
        for (std::uint32_t x = 0; x < w; x += 2) {
          double su = 0, sv = 0;
          for (std::uint32_t dy = 0; dy < 2; ++dy)
            for (std::uint32_t dx = 0; dx < 2; ++dx) {
              double yy, u, v;
              rgb_to_yuv(px(x + dx, y + dy, 0), px(x + dx, y + dy, 1), px(x + dx, y + dy, 2), yy, u, v);
              out[(y + dy) * fmt.bytesperline + x + dx] = to_byte(yy);
              su += u, sv += v;
            }
          uv[(y / 2) * fmt.bytesperline + x] = to_byte(su / 4);
          uv[(y / 2) * fmt.bytesperline + x + 1] = to_byte(sv / 4);
        }
      return fmt.sizeimage;
    }
    case V4L2_PIX_FMT_MJPEG: {  // always the whole frame
      cv::Mat bgr;
      cv::cvtColor(cv::Mat(static_cast<int>(h), static_cast<int>(w), CV_8UC3, const_cast<std::uint8_t*>(rgb.data())),
                   bgr, cv::COLOR_RGB2BGR);
      std::vector<std::uint8_t> jpeg;
      cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, 95});
      if (jpeg.size() > out.size()) return 0;  // cannot happen at sizeimage = 2 w h
      std::copy(jpeg.begin(), jpeg.end(), out.begin());
      return jpeg.size();
    }
    default: return 0;
  }
}

FramePainter test_pattern_painter() {
  // The colour bars are encoded once per format; each frame copies them and re-encodes only
  // the barcode's rows, so the card keeps up with 1080p60 in real time.
  struct Cache {
    v4l2_pix_format fmt{};
    std::vector<std::uint8_t> rgb, base;
  };
  auto cache = std::make_shared<Cache>();
  return [cache](std::span<std::uint8_t> image, const v4l2_pix_format& fmt, std::uint32_t seq,
                 std::int64_t t_ns) -> std::size_t {
    const std::uint32_t w = fmt.width, h = fmt.height, block = w / 40;
    Cache& c = *cache;
    if (c.fmt.width != w || c.fmt.height != h || c.fmt.pixelformat != fmt.pixelformat) {
      c.fmt = fmt;
      c.rgb.resize(static_cast<std::size_t>(w) * h * 3);
      // Colour bars: white, yellow, cyan, green, magenta, red, blue, black (75 %).
      static constexpr std::uint8_t bars[8][3] = {{191, 191, 191}, {191, 191, 0}, {0, 191, 191}, {0, 191, 0},
                                                  {191, 0, 191},   {191, 0, 0},   {0, 0, 191},   {0, 0, 0}};
      for (std::uint32_t y = 0; y < h; ++y)
        for (std::uint32_t x = 0; x < w; ++x)
          std::copy_n(bars[x * 8 / w], 3, &c.rgb[(static_cast<std::size_t>(y) * w + x) * 3]);
      c.base.resize(fmt.sizeimage);
      encode_rgb(c.rgb, fmt, c.base);
    }
    if (fmt.pixelformat != V4L2_PIX_FMT_MJPEG)
      std::copy_n(c.base.begin(), std::min<std::size_t>(image.size(), c.base.size()), image.begin());
    const std::uint64_t t = static_cast<std::uint64_t>(t_ns);
    const std::uint32_t words[kBarcodeRows] = {seq, static_cast<std::uint32_t>(t >> 32), static_cast<std::uint32_t>(t)};
    for (int row = 0; row < kBarcodeRows; ++row)
      for (int bit = 0; bit < kBarcodeBits; ++bit) {
        const std::uint8_t v = (words[row] >> (31 - bit)) & 1 ? 255 : 0;
        for (std::uint32_t y = row * block; y < (row + 1) * block; ++y)
          std::fill_n(&c.rgb[(static_cast<std::size_t>(y) * w + bit * block) * 3], 3 * block, v);
      }
    // A compressed frame is encoded whole; the raw layouts only where the barcode changed.
    return encode_rgb(c.rgb, fmt, image, 0, kBarcodeRows * block + 1);
  };
}

std::optional<Barcode> read_barcode(std::span<const std::uint8_t> rgb, std::uint32_t w, std::uint32_t h) {
  const std::uint32_t block = w / 40;
  if (block < 2 || h < kBarcodeRows * block || rgb.size() < static_cast<std::size_t>(w) * h * 3) return std::nullopt;
  std::uint32_t words[kBarcodeRows] = {};
  for (int row = 0; row < kBarcodeRows; ++row)
    for (int bit = 0; bit < kBarcodeBits; ++bit) {
      const std::size_t x = bit * block + block / 2, y = row * block + block / 2;
      const std::uint8_t* p = &rgb[(y * w + x) * 3];
      const int luma = (p[0] + p[1] + p[2]) / 3;
      if (luma > 64 && luma < 192) return std::nullopt;  // neither black nor white: no barcode here
      words[row] = (words[row] << 1) | (luma >= 192 ? 1u : 0u);
    }
  return Barcode{words[0], static_cast<std::int64_t>((static_cast<std::uint64_t>(words[1]) << 32) | words[2])};
}

}  // namespace lapnav::sim
