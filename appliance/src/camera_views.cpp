#include "lapnav/appliance/camera_views.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "lapnav/appliance/guidance_image.hpp"
#include "lapnav/appliance/video_source.hpp"
#include "lapnav/camera/capture_supervisor.hpp"
#include "lapnav/camera/convert.hpp"
#include "lapnav/core/calib/target_detection.hpp"
#include "lapnav/core/calib/view_guide.hpp"
#include "lapnav/hal/stop_signal.hpp"
#include "lapnav/io/png.hpp"

namespace lapnav::appliance {
namespace {

namespace fs = std::filesystem;
using core::Error;
using core::ErrorKind;

std::vector<fs::path> image_files(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (e.is_regular_file() &&
        (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" || ext == ".tiff"))
      out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

core::Result<CollectedViews> views_from_images(const std::string& dir, const core::calib::Pattern& pattern,
                                               double max_blur) {
  if (!fs::is_directory(dir)) return core::invalid("--images " + dir + ": not a directory");
  const auto files = image_files(dir);
  if (files.empty()) return core::invalid("--images " + dir + ": no images (.png, .jpg, .bmp, .tif) in it");
  CollectedViews c;
  for (std::size_t i = 0; i < files.size() && !hal::stop_requested(); ++i) {
    const std::string name = files[i].filename().string();
    std::printf("[%zu/%zu] %s: ", i + 1, files.size(), name.c_str());
    const cv::Mat grey = cv::imread(files[i].string(), cv::IMREAD_GRAYSCALE);
    if (grey.empty()) {
      std::printf("skipped: not an image OpenCV can read\n");
      continue;
    }
    if (c.width == 0) c.width = static_cast<std::uint32_t>(grey.cols), c.height = static_cast<std::uint32_t>(grey.rows);
    if (static_cast<std::uint32_t>(grey.cols) != c.width || static_cast<std::uint32_t>(grey.rows) != c.height) {
      std::printf("skipped: %dx%d, the first image is %ux%u\n", grey.cols, grey.rows, c.width, c.height);
      continue;
    }
    auto d = core::calib::detect_pattern(grey, pattern, {.max_edge_fraction = max_blur});
    if (!d) {
      std::printf("skipped: %s\n", d.error().message.c_str());
      continue;
    }
    std::printf("%zu features", d.value().image_px.size());
    if (d.value().edge_width_px)
      std::printf(", edges %.1f px (%.2f of a square)", *d.value().edge_width_px,
                  *d.value().edge_width_px / *d.value().square_px);
    std::printf("\n");
    std::fflush(stdout);
    c.views.push_back({name, d.value().image_px, core::calib::target_points_mm(pattern, d.value())});
  }
  return c;
}

core::Result<CollectedViews> views_from_device(const LiveOptions& o, const core::calib::Pattern& pattern) {
  unsigned w = 0, h = 0;
  char extra = 0;
  if (std::sscanf(o.size.c_str(), "%ux%u%c", &w, &h, &extra) != 2 || w == 0 || h == 0)
    return core::invalid("--size: expected WIDTHxHEIGHT such as 720x576, got '" + o.size + "'");
  const std::uint32_t fourcc = camera::fourcc_from_name(o.format);
  if (fourcc == 0)
    return core::invalid("--format: expected a four-character code such as YUYV, got '" + o.format + "'");
  if (!o.save_dir.empty()) {
    std::error_code ec;
    fs::create_directories(o.save_dir, ec);
    if (ec) return core::invalid("--save-views: cannot create " + o.save_dir + ": " + ec.message());
  }
  auto source = make_video_source(o.device);
  if (!source) return source.error();
  const auto& clock = hal::monotonic_clock();
  camera::CaptureSupervisor sup(*source.value().capture, clock,
                                {.fourcc = fourcc, .width = w, .height = h, .fps = o.fps});
  auto n = sup.connect();
  if (!n) return n.error();
  if (!n.value().adjusted.empty()) std::printf("%s\n", n.value().adjusted.c_str());
  CollectedViews c{{}, n.value().width, n.value().height};
  core::calib::ViewGuide guide(pattern, c.width, c.height, {.views = o.views});
  std::printf("calibrating from %s (%ux%u): show the pattern and hold it still in each new position; %s\n",
              o.device.c_str(), c.width, c.height, guide.hint().c_str());
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(c.width) * c.height * 3);
  const std::int64_t deadline = clock.now_ns() + static_cast<std::int64_t>(o.timeout_s * 1e9);
  std::int64_t last_frame_ns = clock.now_ns();
  std::string last_said;
  std::int64_t next_preview_ns = 0;
  while (!guide.done() && !hal::stop_requested()) {
    if (clock.now_ns() > deadline)
      return Error{ErrorKind::timeout, "--timeout-s: " + std::to_string(guide.views().size()) + " of " +
                                           std::to_string(o.views) + " views after " +
                                           std::to_string(static_cast<int>(o.timeout_s)) + " s; nothing written"};
    auto f = sup.next(200);
    if (!f) {
      if (clock.now_ns() - last_frame_ns > 4 * hal::kNsPerS)
        return Error{ErrorKind::port_io,
                     "no frame for 4 s: " + (sup.last_error() ? sup.last_error()->message : std::string("no error"))};
      continue;
    }
    last_frame_ns = clock.now_ns();
    const std::uint32_t sequence = f->sequence;
    const auto converted = camera::convert_to_rgb(*f, rgb);
    if (auto r = sup.release(*f); !r) std::printf("%s\n", r.error().message.c_str());
    if (!converted) return converted.error();
    cv::Mat grey;
    cv::cvtColor(cv::Mat(static_cast<int>(c.height), static_cast<int>(c.width), CV_8UC3, rgb.data()), grey,
                 cv::COLOR_RGB2GRAY);
    char name[32];
    std::snprintf(name, sizeof name, "frame_%06u.png", sequence);
    auto d = core::calib::detect_pattern(grey, pattern, {.max_edge_fraction = o.max_blur});
    const auto step = guide.offer(name, d ? std::optional(d.value()) : std::nullopt, d ? "" : d.error().message);
    if (!o.preview.empty() && (step.verdict == core::calib::GuideVerdict::taken || clock.now_ns() >= next_preview_ns)) {
      cv::Mat picture = cv::Mat(static_cast<int>(c.height), static_cast<int>(c.width), CV_8UC3, rgb.data()).clone();
      draw_guidance(picture, d ? std::optional(d.value()) : std::nullopt, step, guide);
      if (auto s = write_guidance(o.preview, picture); !s) return s.error();
      next_preview_ns = clock.now_ns() + hal::kNsPerS / 2;
    }
    if (step.verdict == core::calib::GuideVerdict::taken) {
      std::printf("[%zu/%zu] %s: %s\n", guide.views().size(), o.views, name, step.say.c_str());
      if (!o.save_dir.empty())
        if (auto s = io::write_png_rgb(o.save_dir + "/" + name, c.width, c.height, rgb); !s) return s.error();
    } else if (step.say != last_said) {
      std::printf("  %s\n", step.say.c_str());
    }
    std::fflush(stdout);
    last_said = step.say;
  }
  c.views = guide.views();
  return c;
}

}  // namespace lapnav::appliance
