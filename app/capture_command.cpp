// lapnav capture: lists or opens a video device (V4L2, libcamera, or the simulated card), captures,
// and writes PNGs and frames.csv; prints frames received, dropped and the measured rate.
#include <glob.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "lapnav/camera/capture_supervisor.hpp"
#include "lapnav/camera/convert.hpp"
#ifdef LAPNAV_HAVE_LIBCAMERA
#include "lapnav/camera/libcamera_capture.hpp"
#endif
#include "lapnav/appliance/video_source.hpp"
#include "lapnav/io/png.hpp"

namespace lapnav::app {
namespace {

struct CaptureOptions {
  std::string device = "sim:pattern", format = "YUYV", size = "1920x1080", out;
  double fps = 60;
  int frames = 100;
  bool list = false;
};

constexpr std::string_view kCommand = "capture";

void print_modes(const std::string& name, const camera::DeviceInfo& info) {
  std::printf("%s: %s (%s, %s)\n", name.c_str(), info.card.c_str(), info.driver.c_str(), info.bus.c_str());
  for (const auto& m : info.modes) {
    std::printf("  %s %ux%u fps", camera::fourcc_name(m.fourcc).c_str(), m.width, m.height);
    for (double f : m.fps) std::printf(" %g", f);
    std::printf("\n");
  }
}

int list_devices(const CaptureOptions& o, bool device_given) {
  std::vector<std::string> names;
  if (device_given) {
    names.push_back(o.device);
  } else {
    glob_t g{};
    if (glob("/dev/video*", 0, nullptr, &g) == 0)
      for (std::size_t i = 0; i < g.gl_pathc; ++i) names.emplace_back(g.gl_pathv[i]);
    globfree(&g);
    if (names.empty()) std::printf("no video devices (/dev/video*)\n");
    names.push_back("sim:pattern");
#ifdef LAPNAV_HAVE_LIBCAMERA
    auto cameras = camera::list_libcamera_cameras();
    if (!cameras) return fail(kCommand, cameras.error().message);
    if (cameras.value().empty()) std::printf("no libcamera cameras\n");
    for (const auto& [name, info] : cameras.value()) print_modes(name, info);
#endif
  }
  int status = 0;
  for (const auto& name : names) {
    auto source = make_video_source(name);
    if (!source) return fail(kCommand, source.error().message);
    auto info = source.value().capture->open();
    if (!info) {
      std::fprintf(stderr, "lapnav capture: %s\n", info.error().message.c_str());
      status = device_given ? 1 : status;
      continue;
    }
    print_modes(name, info.value());
  }
  return status;
}

int run_capture(const CaptureOptions& o, bool device_given) {
  if (o.list) return list_devices(o, device_given);
  unsigned w = 0, h = 0;
  char extra = 0;
  if (std::sscanf(o.size.c_str(), "%ux%u%c", &w, &h, &extra) != 2 || w == 0 || h == 0)
    return fail(kCommand, "--size: expected WIDTHxHEIGHT such as 1920x1080, got '" + o.size + "'");
  const std::uint32_t fourcc = camera::fourcc_from_name(o.format);
  if (fourcc == 0)
    return fail(kCommand, "--format: expected a four-character code such as YUYV or NV12, got '" + o.format + "'");
  if (!o.out.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(o.out, ec);
    if (ec) return fail(kCommand, "cannot create " + o.out + ": " + ec.message());
  }
  auto source = make_video_source(o.device);
  if (!source) return fail(kCommand, source.error().message);
  const auto& clock = hal::monotonic_clock();
  camera::CaptureSupervisor sup(*source.value().capture, clock,
                                {.fourcc = fourcc, .width = w, .height = h, .fps = o.fps});
  auto n = sup.connect();
  if (!n) return fail(kCommand, n.error().message);
  if (!n.value().adjusted.empty()) std::fprintf(stderr, "lapnav capture: %s\n", n.value().adjusted.c_str());
  std::FILE* csv = nullptr;
  if (!o.out.empty()) {
    csv = std::fopen((o.out + "/frames.csv").c_str(), "w");
    if (!csv) return fail(kCommand, "cannot write " + o.out + "/frames.csv");
    std::fprintf(csv, "sequence,t_capture_ns,t_dequeued_ns,width,height,format\n");
  }
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(n.value().width) * n.value().height * 3);
  int got = 0;
  std::int64_t first = 0, last = 0, last_frame_ns = clock.now_ns();
  int status = 0;
  while (got < o.frames && !stop_requested()) {
    auto f = sup.next(200);
    if (!f) {
      if (clock.now_ns() - last_frame_ns > 4 * hal::kNsPerS) {
        status = fail(kCommand,
                      "no frame for 4 s: " + (sup.last_error() ? sup.last_error()->message : std::string("no error")));
        break;
      }
      continue;
    }
    last_frame_ns = clock.now_ns();
    if (got == 0) first = f->t_capture_ns;
    last = f->t_capture_ns;
    ++got;
    if (csv) {
      std::fprintf(csv, "%u,%lld,%lld,%u,%u,%s\n", f->sequence, static_cast<long long>(f->t_capture_ns),
                   static_cast<long long>(f->t_dequeued_ns), f->width, f->height,
                   camera::fourcc_name(f->fourcc).c_str());
      char name[64];
      std::snprintf(name, sizeof name, "/frame_%06u.png", f->sequence);
      // Converted and written before the buffer goes back; a recording would copy instead.
      if (auto c = camera::convert_to_rgb(*f, rgb); !c) {
        status = fail(kCommand, c.error().message);
        break;
      }
      if (auto s = io::write_png_rgb(o.out + name, f->width, f->height, rgb); !s) {
        status = fail(kCommand, s.error().message);
        break;
      }
    }
    if (auto r = sup.release(*f); !r) std::fprintf(stderr, "lapnav capture: %s\n", r.error().message.c_str());
  }
  if (csv) std::fclose(csv);
  const auto& c = sup.counters();
  const double rate = got > 1 ? (got - 1) / (static_cast<double>(last - first) * 1e-9) : 0.0;
  std::printf("frames=%d dropped=%llu rate=%.2f fps timeouts=%llu device_losses=%llu reconnects=%llu\n", got,
              static_cast<unsigned long long>(c.dropped), rate, static_cast<unsigned long long>(c.timeouts),
              static_cast<unsigned long long>(c.device_losses), static_cast<unsigned long long>(c.reconnects));
  return status;
}

}  // namespace

Command add_capture_command(CLI::App& app) {
  auto o = std::make_shared<CaptureOptions>();
  CLI::App* cmd = app.add_subcommand("capture", "capture video frames (V4L2, libcamera or the simulated card)");
  auto* device = cmd->add_option("--device", o->device, kVideoDeviceHelp);
  cmd->add_option("--format", o->format, "four-character code: YUYV, UYVY, NV12, RGB3, BGR3");
  cmd->add_option("--size", o->size, "WIDTHxHEIGHT");
  cmd->add_option("--fps", o->fps, "frames per second")->check(CLI::PositiveNumber);
  cmd->add_option("--frames", o->frames, "stop after this many frames")->check(CLI::PositiveNumber);
  cmd->add_option("--out", o->out, "directory for PNGs and frames.csv");
  cmd->add_flag("--list", o->list, "list devices and their formats");
  return [o, device] { return run_capture(*o, device->count() > 0); };
}

}  // namespace lapnav::app
