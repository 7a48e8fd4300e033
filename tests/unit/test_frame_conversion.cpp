// Conversion of every capture format to RGB (camera/convert, OpenCV) against an exact BT.601
// decode of the same bytes, round trips from RGB through the simulated card's encoder, and
// the test pattern's barcode read back from converted frames, through the card and driver.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <random>
#include <vector>

#include "lapnav/camera/convert.hpp"
#include "lapnav/camera/v4l2_capture.hpp"
#include "lapnav/io/png.hpp"
#include "lapnav/sim/lockstep_clock.hpp"
#include "lapnav/sim/test_pattern.hpp"

namespace lapnav {
namespace {

const std::uint32_t kFormats[] = {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_UYVY, V4L2_PIX_FMT_NV12, V4L2_PIX_FMT_RGB24,
                                  V4L2_PIX_FMT_BGR24};

v4l2_pix_format layout(std::uint32_t fourcc, std::uint32_t w, std::uint32_t h) {
  v4l2_pix_format f{};
  f.pixelformat = fourcc;
  f.width = w;
  f.height = h;
  EXPECT_TRUE(sim::pixel_layout(fourcc, w, h, f.bytesperline, f.sizeimage));
  return f;
}

camera::Frame frame_of(const v4l2_pix_format& f, const std::vector<std::uint8_t>& bytes) {
  camera::Frame fr;
  fr.fourcc = f.pixelformat;
  fr.width = f.width;
  fr.height = f.height;
  fr.bytesperline = f.bytesperline;
  fr.data = bytes;
  return fr;
}

// Flat 2x2 blocks of random colour (chroma subsampling then loses nothing), or greys.
std::vector<std::uint8_t> blocks(std::uint32_t w, std::uint32_t h, bool grey, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w) * h * 3);
  for (std::uint32_t y = 0; y < h; y += 2)
    for (std::uint32_t x = 0; x < w; x += 2) {
      std::uint8_t c[3];
      for (auto& v : c) v = static_cast<std::uint8_t>(rng());
      if (grey) c[1] = c[2] = c[0];
      for (std::uint32_t dy = 0; dy < 2; ++dy)
        for (std::uint32_t dx = 0; dx < 2; ++dx)
          for (int k = 0; k < 3; ++k) rgb[((y + dy) * w + x + dx) * 3 + k] = c[k];
    }
  return rgb;
}

// The exact inverse of BT.601 limited range on one pixel's Y, U, V.
void exact_rgb(double y, double u, double v, double out[3]) {
  const double c = 1.164383 * (y - 16);
  out[0] = c + 1.596027 * (v - 128);
  out[1] = c - 0.391762 * (u - 128) - 0.812968 * (v - 128);
  out[2] = c + 2.017232 * (u - 128);
  for (int k = 0; k < 3; ++k) out[k] = std::clamp(out[k], 0.0, 255.0);
}

// Y, U, V of pixel (x, y) read straight from the layout.
void yuv_at(const v4l2_pix_format& f, const std::vector<std::uint8_t>& b, std::uint32_t x, std::uint32_t y, double& Y,
            double& U, double& V) {
  if (f.pixelformat == V4L2_PIX_FMT_NV12) {
    Y = b[y * f.bytesperline + x];
    const std::size_t uv = static_cast<std::size_t>(f.bytesperline) * f.height + (y / 2) * f.bytesperline + (x & ~1u);
    U = b[uv], V = b[uv + 1];
    return;
  }
  const std::uint8_t* p = &b[y * f.bytesperline + (x & ~1u) * 2];
  if (f.pixelformat == V4L2_PIX_FMT_YUYV) {
    Y = p[(x & 1) * 2], U = p[1], V = p[3];
  } else {
    Y = p[1 + (x & 1) * 2], U = p[0], V = p[2];
  }
}

TEST(FrameConversion, ToByteIsLroundClampedForEveryHalfAndItsNeighbours) {
  // The encoders' rounding (sim::to_byte) must be std::lround clamped to 0..255, bit for bit:
  // on a fine grid, at every half and one ulp either side of it, and out of range (where
  // lround itself still fits a long: beyond, lround's value is unspecified and to_byte clamps).
  const auto reference = [](double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); };
  std::vector<double> values = {-1e15, -256.5, -0.5, -0.0, 0.0, 255.0, 255.49999999999997, 255.5, 1e15};
  for (int k = -2048; k <= 258 * 1024; ++k) values.push_back(k / 1024.0);
  for (int k = -1; k <= 256; ++k)
    for (const double half : {k + 0.5, static_cast<double>(static_cast<float>(k + 0.5))})
      values.insert(values.end(), {half, std::nextafter(half, -1e9), std::nextafter(half, 1e9),
                                   static_cast<double>(std::nextafter(static_cast<float>(half), -1e9f))});
  for (const double v : values) ASSERT_EQ(sim::to_byte(v), reference(v)) << std::setprecision(17) << v;
  EXPECT_EQ(sim::to_byte(std::nan("")), 0);
  EXPECT_EQ(sim::to_byte(1e300), 255);
  EXPECT_EQ(sim::to_byte(-1e300), 0);
}

TEST(FrameConversion, EveryFormatMatchesAnExactDecodeWithinOneLevel) {
  for (auto [w, h] : {std::pair{720u, 576u}, std::pair{1920u, 1080u}})
    for (std::uint32_t fourcc : kFormats) {
      SCOPED_TRACE(camera::fourcc_name(fourcc) + " " + std::to_string(w));
      const v4l2_pix_format f = layout(fourcc, w, h);
      const auto src = blocks(w, h, false, fourcc ^ w);
      std::vector<std::uint8_t> bytes(f.sizeimage);
      sim::encode_rgb(src, f, bytes);
      std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w) * h * 3);
      ASSERT_TRUE(camera::convert_to_rgb(frame_of(f, bytes), rgb).ok());
      const bool yuv = fourcc != V4L2_PIX_FMT_RGB24 && fourcc != V4L2_PIX_FMT_BGR24;
      double worst = 0;
      for (std::uint32_t y = 0; y < h; ++y)
        for (std::uint32_t x = 0; x < w; ++x) {
          double ref[3];
          if (yuv) {
            double Y, U, V;
            yuv_at(f, bytes, x, y, Y, U, V);
            exact_rgb(Y, U, V, ref);
          } else {
            for (int k = 0; k < 3; ++k) ref[k] = src[(y * w + x) * 3 + k];
          }
          for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(rgb[(y * w + x) * 3 + k] - ref[k]));
        }
      EXPECT_LE(worst, 1.0);
      if (!yuv) {
        EXPECT_EQ(worst, 0.0);
      }
    }
}

TEST(FrameConversion, RoundTripsFromRgbLoseOnlyTheQuantisation) {
  for (std::uint32_t fourcc : kFormats)
    for (bool grey : {true, false}) {
      SCOPED_TRACE(camera::fourcc_name(fourcc) + (grey ? " grey" : " colour"));
      const v4l2_pix_format f = layout(fourcc, 768, 576);
      const auto src = blocks(768, 576, grey, 5);
      std::vector<std::uint8_t> bytes(f.sizeimage), rgb(src.size());
      sim::encode_rgb(src, f, bytes);
      ASSERT_TRUE(camera::convert_to_rgb(frame_of(f, bytes), rgb).ok());
      int worst = 0;
      for (std::size_t i = 0; i < src.size(); ++i) worst = std::max(worst, std::abs(rgb[i] - src[i]));
      // Greys: Y alone, 219 codes for 256 levels. Colours: 8-bit chroma adds up to ~2 levels.
      EXPECT_LE(worst, grey ? 1 : 3);
    }
}

TEST(Png, WritesAndReadsBackEveryByte) {
  const auto src = blocks(64, 48, false, 9);
  const std::string path = (std::filesystem::temp_directory_path() / "lapnav_png_test.png").string();
  ASSERT_TRUE(io::write_png_rgb(path, 64, 48, src).ok());
  const auto back = io::read_png_rgb(path);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back.value().width, 64u);
  EXPECT_EQ(back.value().height, 48u);
  EXPECT_EQ(back.value().rgb, src);
  std::filesystem::remove(path);
  EXPECT_FALSE(io::write_png_rgb("/nonexistent-dir/x.png", 64, 48, src).ok());
  EXPECT_FALSE(io::write_png_rgb(path, 64, 49, src).ok());  // too little data
  EXPECT_FALSE(io::read_png_rgb("/nonexistent-dir/x.png").ok());
}

TEST(FrameConversion, UnknownFormatsAndShortBuffersAreRefused) {
  const v4l2_pix_format f = layout(V4L2_PIX_FMT_YUYV, 720, 576);
  std::vector<std::uint8_t> bytes(f.sizeimage), rgb(10);
  auto fr = frame_of(f, bytes);
  EXPECT_FALSE(camera::convert_to_rgb(fr, rgb).ok());
  rgb.resize(720 * 576 * 3);
  fr.fourcc = V4L2_PIX_FMT_H264;
  auto r = camera::convert_to_rgb(fr, rgb);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "no conversion from H264 to RGB");
  fr.fourcc = V4L2_PIX_FMT_MJPEG;  // zeros are no JPEG
  r = camera::convert_to_rgb(fr, rgb);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "MJPEG frame 0 does not decode");
}

TEST(FrameConversion, MjpegRoundTripIsCloseAndTheWrongSizeIsRefused) {
  v4l2_pix_format f = layout(V4L2_PIX_FMT_MJPEG, 720, 576);
  std::vector<std::uint8_t> bytes(f.sizeimage), rgb(720 * 576 * 3);
  // The card's own pattern: flat bars and blocks, what a JPEG keeps well.
  const std::size_t used = sim::test_pattern_painter()(bytes, f, 7, 123456789);
  ASSERT_GT(used, 0u);
  ASSERT_LT(used, f.sizeimage);
  bytes.resize(used);
  ASSERT_TRUE(camera::convert_to_rgb(frame_of(f, bytes), rgb).ok());
  const auto code = sim::read_barcode(rgb, 720, 576);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(code->sequence, 7u);
  EXPECT_EQ(code->t_ns, 123456789);
  camera::Frame wrong = frame_of(f, bytes);
  wrong.width = 1280;
  wrong.height = 720;
  std::vector<std::uint8_t> big(1280 * 720 * 3);
  const auto r = camera::convert_to_rgb(wrong, big);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "MJPEG frame 0 decodes to 720x576, not the negotiated 1280x720");
}

TEST(TestPattern, BarcodeCarriesSequenceAndCaptureTimeThroughCardDriverAndConversion) {
  for (std::uint32_t fourcc : {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_UYVY, V4L2_PIX_FMT_NV12, V4L2_PIX_FMT_RGB24,
                               V4L2_PIX_FMT_BGR24, V4L2_PIX_FMT_MJPEG}) {
    SCOPED_TRACE(camera::fourcc_name(fourcc));
    sim::LockstepClock clock(1'234'567'890'123);
    sim::SimCaptureCard card(clock, {}, sim::test_pattern_painter());
    camera::V4l2Capture cap(card, clock, "sim:pattern");
    ASSERT_TRUE(cap.open().ok());
    auto n = cap.configure({.fourcc = fourcc, .width = 720, .height = 576, .fps = 25});
    ASSERT_TRUE(n.ok());
    ASSERT_TRUE(n.value().adjusted.empty());
    std::vector<std::uint8_t> rgb(720 * 576 * 3);
    for (int i = 0; i < 30; ++i) {
      auto f = cap.next(200);
      ASSERT_TRUE(f.ok());
      ASSERT_TRUE(camera::convert_to_rgb(f.value(), rgb).ok());
      const auto code = sim::read_barcode(rgb, 720, 576);
      ASSERT_TRUE(code.has_value());
      EXPECT_EQ(code->sequence, f.value().sequence);
      // The buffer's timestamp has microsecond resolution; the barcode has the nanoseconds.
      EXPECT_NEAR(static_cast<double>(code->t_ns - f.value().t_capture_ns), 0.0, 1000.0);
      ASSERT_TRUE(cap.release(f.value()).ok());
    }
  }
  // A picture without the barcode is not misread as one.
  std::vector<std::uint8_t> grey(720 * 576 * 3, 128);
  EXPECT_FALSE(sim::read_barcode(grey, 720, 576).has_value());
}

}  // namespace
}  // namespace lapnav
