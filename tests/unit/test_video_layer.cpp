// The video layer: each capture format converted on the GPU as OpenCV converts it on
// the CPU, the map undistortion as cv::remap does it, and the grid of quads measured on the
// GPU against the exact map for N = 4 ... 128 (thesis sec. 4.3.2).
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "gl_fixture.hpp"
#include "lapnav/camera/convert.hpp"
#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/render/render_target.hpp"
#include "lapnav/render/video_layer.hpp"
#include "lapnav/sim/test_pattern.hpp"

namespace lapnav::render {
namespace {

using Video = GlTest;

// A PAL laparoscope with strong barrel distortion (as test_undistortion.cpp's).
core::CameraModel pal_lens() {
  core::CameraModel c;
  c.width = 768;
  c.height = 576;
  c.fx = 620;
  c.fy = 615;
  c.cx = 380.5;
  c.cy = 290.25;
  c.k1 = -0.32;
  c.k2 = 0.12;
  c.p1 = 0.001;
  c.p2 = -0.0005;
  return c;
}

// Smooth colour content: sums of a few random sinusoids per channel.
std::vector<std::uint8_t> smooth_rgb(std::uint32_t w, std::uint32_t h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> f(0.01, 0.08), phase(0, 6.3);
  double fx[3], fy[3], ph[3];
  for (int c = 0; c < 3; ++c) fx[c] = f(rng), fy[c] = f(rng), ph[c] = phase(rng);
  std::vector<std::uint8_t> rgb(std::size_t{w} * h * 3);
  for (std::uint32_t y = 0; y < h; ++y)
    for (std::uint32_t x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c)
        rgb[(std::size_t{y} * w + x) * 3 + static_cast<std::size_t>(c)] =
            static_cast<std::uint8_t>(std::lround(127.5 + 110 * std::sin(fx[c] * x + fy[c] * y + ph[c])));
  return rgb;
}

struct EncodedFrame {
  std::vector<std::uint8_t> bytes;
  camera::Frame frame;
};

EncodedFrame encode(const std::vector<std::uint8_t>& rgb, std::uint32_t w, std::uint32_t h, std::uint32_t fourcc) {
  v4l2_pix_format fmt{};
  fmt.width = w;
  fmt.height = h;
  fmt.pixelformat = fourcc;
  fmt.bytesperline =
      fourcc == V4L2_PIX_FMT_NV12 ? w : w * (fourcc == V4L2_PIX_FMT_YUYV || fourcc == V4L2_PIX_FMT_UYVY ? 2 : 3);
  fmt.sizeimage = fourcc == V4L2_PIX_FMT_NV12 ? w * h * 3 / 2 : fmt.bytesperline * h;
  EncodedFrame e;
  e.bytes.resize(fmt.sizeimage);
  sim::encode_rgb(rgb, fmt, e.bytes);
  e.frame.fourcc = fourcc;
  e.frame.width = w;
  e.frame.height = h;
  e.frame.bytesperline = fmt.bytesperline;
  e.frame.data = e.bytes;
  return e;
}

// The layer's corrected image, 8-bit RGB, top row first.
std::vector<std::uint8_t> render(const VideoLayer& layer, const core::CameraModel& corrected) {
  auto target = RenderTarget::create(corrected.width, corrected.height);
  EXPECT_TRUE(target);
  target.value().bind();
  layer.draw();
  const auto rgba = target.value().read_rgba8();
  std::vector<std::uint8_t> rgb(rgba.size() / 4 * 3);
  for (std::size_t i = 0; i < rgba.size() / 4; ++i)
    for (int c = 0; c < 3; ++c) rgb[i * 3 + static_cast<std::size_t>(c)] = rgba[i * 4 + static_cast<std::size_t>(c)];
  return rgb;
}

TEST_F(Video, EachCaptureFormatConvertsAsOpenCvDoes) {
  const std::uint32_t w = 320, h = 240;
  core::CameraModel pinhole;
  pinhole.width = w, pinhole.height = h, pinhole.fx = pinhole.fy = 300, pinhole.cx = 159.5, pinhole.cy = 119.5;
  const auto rgb = smooth_rgb(w, h, 4);
  for (const std::uint32_t fourcc :
       {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_UYVY, V4L2_PIX_FMT_NV12, V4L2_PIX_FMT_RGB24, V4L2_PIX_FMT_BGR24}) {
    SCOPED_TRACE(camera::fourcc_name(fourcc));
    const EncodedFrame e = encode(rgb, w, h, fourcc);
    std::vector<std::uint8_t> reference(std::size_t{w} * h * 3);
    ASSERT_TRUE(camera::convert_to_rgb(e.frame, reference));
    auto layer = VideoLayer::create(pinhole, pinhole, fourcc, {Undistortion::map});
    ASSERT_TRUE(layer) << layer.error().message;
    ASSERT_TRUE(layer.value().upload(e.frame));
    const auto gpu = render(layer.value(), pinhole);
    int worst = 0;
    for (std::size_t i = 0; i < gpu.size(); ++i) worst = std::max(worst, std::abs(int(gpu[i]) - int(reference[i])));
    // OpenCV's fixed-point BT.601 against the shader's floats; the RGB layouts are copies.
    EXPECT_LE(worst, fourcc == V4L2_PIX_FMT_RGB24 || fourcc == V4L2_PIX_FMT_BGR24 ? 0 : 2);
  }
}

TEST_F(Video, MapUndistortionIsCvRemap) {
  const core::CameraModel lens = pal_lens(), corrected = core::pinhole_of(lens);
  const auto rgb = smooth_rgb(lens.width, lens.height, 9);
  const EncodedFrame e = encode(rgb, lens.width, lens.height, V4L2_PIX_FMT_RGB24);
  auto layer = VideoLayer::create(lens, corrected, V4L2_PIX_FMT_RGB24, {Undistortion::map});
  ASSERT_TRUE(layer) << layer.error().message;
  ASSERT_TRUE(layer.value().upload(e.frame));
  const auto gpu = render(layer.value(), corrected);
  const core::UndistortionMap m = core::make_undistortion_map(lens, corrected);
  const cv::Mat map_x(static_cast<int>(m.height), static_cast<int>(m.width), CV_32F,
                      const_cast<float*>(m.source_x.data())),
      map_y(static_cast<int>(m.height), static_cast<int>(m.width), CV_32F, const_cast<float*>(m.source_y.data()));
  cv::Mat source(static_cast<int>(lens.height), static_cast<int>(lens.width), CV_8UC3,
                 const_cast<std::uint8_t*>(rgb.data())),
      expected;
  cv::remap(source, expected, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  // Away from the capture's edge, where the two treat the border differently.
  double sum = 0;
  int worst = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < m.source_x.size(); ++i) {
    const double x = m.source_x[i], y = m.source_y[i];
    if (x < 1 || y < 1 || x > lens.width - 2.0 || y > lens.height - 2.0) continue;
    for (std::size_t c = 0; c < 3; ++c) {
      const int d = std::abs(int(gpu[i * 3 + c]) - int(expected.data[i * 3 + c]));
      worst = std::max(worst, d);
      sum += d;
    }
    ++n;
  }
  ASSERT_GT(n, 300000u);
  std::printf("map undistortion against cv::remap: worst %d levels, mean %.3f over %zu pixels\n", worst,
              sum / (3.0 * static_cast<double>(n)), n);
  EXPECT_LE(worst, 3);  // both interpolate with fixed-point weights (llvmpipe 8 bits, OpenCV 5)
  EXPECT_LT(sum / (3.0 * static_cast<double>(n)), 0.5);
}

// What the undistortion samples, per corrected pixel, against the exact map: max and RMS px.
core::GridError gpu_error(const core::CameraModel& lens, const VideoLayerOptions& options) {
  const core::CameraModel corrected = core::pinhole_of(lens);
  auto layer = VideoLayer::create(lens, corrected, V4L2_PIX_FMT_RGB24, options);
  EXPECT_TRUE(layer);
  auto target = RenderTarget::create(corrected.width, corrected.height, ColourFormat::rgba32f);
  EXPECT_TRUE(target);
  target.value().bind();
  layer.value().draw_source_coordinates();
  const auto xy = target.value().read_rgba32f();
  const core::UndistortionMap m = core::make_undistortion_map(lens, corrected);
  core::GridError e;
  double sum2 = 0;
  for (std::size_t i = 0; i < m.source_x.size(); ++i) {
    const double d = std::hypot(xy[i * 4] - m.source_x[i], xy[i * 4 + 1] - m.source_y[i]);
    e.max_px = std::max(e.max_px, d);
    sum2 += d * d;
  }
  e.rms_px = std::sqrt(sum2 / static_cast<double>(m.source_x.size()));
  return e;
}

TEST_F(Video, GridErrorAgainstTheExactModelShrinksWithN) {
  const core::CameraModel lens = pal_lens();
  double previous = 1e9;
  for (const int n : {4, 8, 16, 32, 64, 128}) {
    const core::GridError gpu = gpu_error(lens, {Undistortion::grid, n});
    const core::GridError cpu = core::grid_error(lens, core::pinhole_of(lens), n);
    std::printf("N = %3d: GPU (two triangles a quad) max %.4f px, RMS %.4f px; CPU bilinear quads max %.4f px\n", n,
                gpu.max_px, gpu.rms_px, cpu.max_px);
    EXPECT_LT(gpu.max_px, previous);
    previous = gpu.max_px;
    if (n == 32) {
      EXPECT_LT(gpu.max_px, 0.25);  // the default grid
    }
  }
  EXPECT_LT(gpu_error(lens, {Undistortion::map}).max_px, 1e-3);  // the map is the model, to float precision
}

TEST_F(Video, RefusesWhatItCannotDraw) {
  const core::CameraModel lens = pal_lens();
  EXPECT_FALSE(VideoLayer::create(lens, lens, V4L2_PIX_FMT_MJPEG));
  EXPECT_FALSE(VideoLayer::create(lens, lens, V4L2_PIX_FMT_YUYV, {Undistortion::grid, 0}));
  auto layer = VideoLayer::create(lens, lens, V4L2_PIX_FMT_YUYV);
  ASSERT_TRUE(layer);
  const auto rgb = smooth_rgb(320, 240, 1);
  const EncodedFrame small = encode(rgb, 320, 240, V4L2_PIX_FMT_YUYV);
  const core::Status s = layer.value().upload(small.frame);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message, "a YUYV 320x240 frame for a YUYV 768x576 video layer");
  EncodedFrame short_frame = encode(smooth_rgb(768, 576, 2), 768, 576, V4L2_PIX_FMT_YUYV);
  short_frame.frame.data = short_frame.frame.data.first(1000);
  EXPECT_FALSE(layer.value().upload(short_frame.frame));
}

}  // namespace
}  // namespace lapnav::render
