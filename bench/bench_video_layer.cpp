// The video layer's undistortion, error against run time (docs/testing.md "Error against run
// time"): for the thesis' grid of N x N quads (N = 4 ... 128) and the per-pixel
// map, on a 768 x 576 PAL laparoscope with strong barrel distortion, the error of the source
// point each corrected pixel samples (max and RMS px, measured on the GPU against the exact
// model) next to the time per frame (YUYV upload, conversion and undistortion, glFinish'ed),
// and that time as a ratio to the map's, measured in the same run on this machine's GL
// (llvmpipe here). The baseline beside them is OpenCV doing the same work on the CPU: the YUYV
// frame converted (cv::cvtColor) and undistorted by cv::remap, bilinear, through the same exact
// map in OpenCV's fixed-point form (cv::convertMaps, 1/32 px), on 1 and on 2 threads; its
// error is that fixed-point form's. Writes build/reports/undistortion_gpu.csv.
#include <linux/videodev2.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <vector>

#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/render/egl_context.hpp"
#include "lapnav/render/render_target.hpp"
#include "lapnav/render/video_layer.hpp"

namespace core = lapnav::core;
namespace render = lapnav::render;

namespace {

core::CameraModel pal_lens() {
  core::CameraModel c;
  c.width = 768, c.height = 576, c.fx = 620, c.fy = 615, c.cx = 380.5, c.cy = 290.25;
  c.k1 = -0.32, c.k2 = 0.12, c.p1 = 0.001, c.p2 = -0.0005;
  return c;
}

struct Row {
  std::string method;
  int n = 0;
  core::GridError error;
  double ms = 0;
};

Row measure(const core::CameraModel& lens, const render::VideoLayerOptions& options,
            const std::vector<std::uint8_t>& yuyv) {
  const core::CameraModel corrected = core::pinhole_of(lens);
  Row row{options.undistortion == render::Undistortion::map ? "map" : "grid",
          options.undistortion == render::Undistortion::map ? 0 : options.grid_n};
  auto layer = render::VideoLayer::create(lens, corrected, V4L2_PIX_FMT_YUYV, options);
  auto coordinates = render::RenderTarget::create(corrected.width, corrected.height, render::ColourFormat::rgba32f);
  auto image = render::RenderTarget::create(corrected.width, corrected.height);
  if (!layer || !coordinates || !image) {
    std::fprintf(stderr, "bench_video_layer: %s\n", !layer ? layer.error().message.c_str() : "no render target");
    std::exit(1);
  }
  coordinates.value().bind();
  layer.value().draw_source_coordinates();
  const auto xy = coordinates.value().read_rgba32f();
  const core::UndistortionMap m = core::make_undistortion_map(lens, corrected);
  double sum2 = 0;
  for (std::size_t i = 0; i < m.source_x.size(); ++i) {
    const double d = std::hypot(xy[i * 4] - m.source_x[i], xy[i * 4 + 1] - m.source_y[i]);
    row.error.max_px = std::max(row.error.max_px, d);
    sum2 += d * d;
  }
  row.error.rms_px = std::sqrt(sum2 / static_cast<double>(m.source_x.size()));

  lapnav::camera::Frame frame;
  frame.fourcc = V4L2_PIX_FMT_YUYV, frame.width = lens.width, frame.height = lens.height,
  frame.bytesperline = lens.width * 2;
  frame.data = yuyv;
  image.value().bind();
  const int frames = 40;
  auto start = std::chrono::steady_clock::now();
  for (int i = -5; i < frames; ++i) {  // five to warm up
    if (i == 0) {
      glFinish();
      start = std::chrono::steady_clock::now();
    }
    (void)layer.value().upload(frame);
    layer.value().draw();
  }
  glFinish();
  row.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() / frames;
  return row;
}

// OpenCV's remap through the exact map's fixed-point form, on `threads` threads.
Row measure_remap(const core::CameraModel& lens, const std::vector<std::uint8_t>& yuyv, int threads) {
  const core::CameraModel corrected = core::pinhole_of(lens);
  core::UndistortionMap m = core::make_undistortion_map(lens, corrected);
  const int w = static_cast<int>(m.width), h = static_cast<int>(m.height);
  const cv::Mat map_x(h, w, CV_32F, m.source_x.data()), map_y(h, w, CV_32F, m.source_y.data());
  cv::Mat fixed_xy, fixed_fraction;
  cv::convertMaps(map_x, map_y, fixed_xy, fixed_fraction, CV_16SC2);
  Row row{"remap/" + std::to_string(threads) + "t", 0, {}, 0};
  double sum2 = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const cv::Vec2s whole = fixed_xy.at<cv::Vec2s>(y, x);
      const int fraction = fixed_fraction.at<std::uint16_t>(y, x);
      const double sx = whole[0] + (fraction % cv::INTER_TAB_SIZE) / double{cv::INTER_TAB_SIZE};
      const double sy = whole[1] + (fraction / cv::INTER_TAB_SIZE) / double{cv::INTER_TAB_SIZE};
      const std::size_t i = static_cast<std::size_t>(y) * m.width + static_cast<std::size_t>(x);
      const double d = std::hypot(sx - m.source_x[i], sy - m.source_y[i]);
      row.error.max_px = std::max(row.error.max_px, d);
      sum2 += d * d;
    }
  row.error.rms_px = std::sqrt(sum2 / static_cast<double>(m.source_x.size()));
  cv::setNumThreads(threads);
  const cv::Mat frame(static_cast<int>(lens.height), static_cast<int>(lens.width), CV_8UC2,
                      const_cast<std::uint8_t*>(yuyv.data()));
  cv::Mat rgb, out;
  const int frames = 40;
  auto start = std::chrono::steady_clock::now();
  for (int i = -5; i < frames; ++i) {  // five to warm up
    if (i == 0) start = std::chrono::steady_clock::now();
    cv::cvtColor(frame, rgb, cv::COLOR_YUV2RGB_YUYV);
    cv::remap(rgb, out, fixed_xy, fixed_fraction, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  }
  row.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() / frames;
  return row;
}

}  // namespace

int main() {
  ::setenv("LP_NUM_THREADS", "2", 0);  // the machine's two cores
  auto context = render::EglContext::create_headless();
  if (!context) {
    std::fprintf(stderr, "bench_video_layer: %s\n", context.error().message.c_str());
    return 1;
  }
  const core::CameraModel lens = pal_lens();
  std::vector<std::uint8_t> yuyv(std::size_t{lens.width} * lens.height * 2);
  for (std::size_t i = 0; i < yuyv.size(); ++i) yuyv[i] = static_cast<std::uint8_t>(16 + (i * 7919) % 220);
  std::vector<Row> rows{measure(lens, {render::Undistortion::map}, yuyv)};
  for (const int n : {4, 8, 16, 32, 64, 128}) rows.push_back(measure(lens, {render::Undistortion::grid, n}, yuyv));
  for (const int threads : {1, 2}) rows.push_back(measure_remap(lens, yuyv, threads));
  std::filesystem::create_directories("build/reports");
  std::FILE* f = std::fopen("build/reports/undistortion_gpu.csv", "w");
  if (f) std::fprintf(f, "method,n,max_px,rms_px,ms_per_frame,ratio_to_map\n");
  std::printf("%s\n%-9s %5s %10s %10s %10s %8s\n", context.value()->description().c_str(), "method", "N", "max px",
              "RMS px", "ms/frame", "x map");
  for (const Row& r : rows) {
    const double ratio = r.ms / rows.front().ms;
    std::printf("%-9s %5d %10.4f %10.4f %10.2f %8.2f\n", r.method.c_str(), r.n, r.error.max_px, r.error.rms_px, r.ms,
                ratio);
    if (f)
      std::fprintf(f, "%s,%d,%.6f,%.6f,%.3f,%.3f\n", r.method.c_str(), r.n, r.error.max_px, r.error.rms_px, r.ms,
                   ratio);
  }
  if (f) std::fclose(f);
  return 0;
}
