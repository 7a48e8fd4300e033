// lapnav capture: lists or opens a video device (V4L2, libcamera, or the simulated card), captures,
// records the frames (a session recording, docs/recording.md), and with --png writes them out as
// PNGs and frames.csv once capture ends; prints frames received, dropped and the measured rate.
#include <glob.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <map>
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
#include "lapnav/record/session_recorder.hpp"
#include "lapnav/record/software_version.hpp"
#include "lapnav/record/video_messages.hpp"

namespace lapnav::app {
namespace {

struct CaptureOptions {
  std::string device = "sim:pattern", format = "YUYV", size = "1920x1080", out, compression = "none";
  double fps = 60;
  int frames = 100;
  bool list = false, png = false;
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

std::string capture_config_json(const CaptureOptions& o) {
  return nlohmann::json{{"command", "capture"},
                        {"device", o.device},
                        {"format", o.format},
                        {"size", o.size},
                        {"fps", o.fps},
                        {"frames", o.frames},
                        {"compression", o.compression},
                        {"software", record::software_version()}}
      .dump();
}

// The recording's frames as frame_NNNNNN.png and frames.csv in `dir` (docs/formats.md "Capture output").
class PngSnapshots final : public io::McapVisitor {
 public:
  explicit PngSnapshots(std::string dir) : dir_(std::move(dir)) {}
  core::Status open() {
    csv_ = std::fopen((dir_ + "/frames.csv").c_str(), "w");
    if (!csv_) return core::invalid(dir_ + "/frames.csv", "cannot write");
    std::fprintf(csv_, "sequence,t_capture_ns,t_dequeued_ns,width,height,format\n");
    return {};
  }
  ~PngSnapshots() override {
    if (csv_) std::fclose(csv_);
  }
  void schema(const io::McapSchema& s) override { schemas_[s.id] = s.name; }
  void message(const io::McapChannel& c, const io::McapMessage& m) override {
    if (!status_ || (c.topic != record::kImageTopic && c.topic != record::kCompressedImageTopic)) return;
    auto f = record::decode_video_message(schemas_[c.schema_id], c, m);
    if (!f) {
      status_ = f.error();
      return;
    }
    const auto& frame = f.value();
    rgb_.resize(static_cast<std::size_t>(frame.width) * frame.height * 3);
    char name[64];
    std::snprintf(name, sizeof name, "/frame_%06u.png", frame.sequence);
    if (auto c2 = camera::convert_to_rgb(frame, rgb_); !c2) {
      status_ = c2;
      return;
    }
    if (auto w = io::write_png_rgb(dir_ + name, frame.width, frame.height, rgb_); !w) {
      status_ = w;
      return;
    }
    std::fprintf(csv_, "%u,%lld,%lld,%u,%u,%s\n", frame.sequence, static_cast<long long>(frame.t_capture_ns),
                 static_cast<long long>(frame.t_dequeued_ns), frame.width, frame.height,
                 camera::fourcc_name(frame.fourcc).c_str());
  }
  const core::Status& status() const { return status_; }

 private:
  std::string dir_;
  std::FILE* csv_ = nullptr;
  std::map<std::uint16_t, std::string> schemas_;
  std::vector<std::uint8_t> rgb_;
  core::Status status_;
};

core::Status write_png_snapshots(const std::string& recording, const std::string& dir) {
  PngSnapshots png(dir);
  if (auto st = png.open(); !st) return st;
  auto report = io::read_mcap(recording, png);
  if (!report) return report.error();
  return png.status();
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
  auto source = make_video_source(o.device);
  if (!source) return fail(kCommand, source.error().message);
  const auto& clock = hal::monotonic_clock();
  camera::CaptureSupervisor sup(*source.value().capture, clock,
                                {.fourcc = fourcc, .width = w, .height = h, .fps = o.fps});
  auto n = sup.connect();
  if (!n) return fail(kCommand, n.error().message);
  if (!n.value().adjusted.empty()) std::fprintf(stderr, "lapnav capture: %s\n", n.value().adjusted.c_str());
  // The recording starts once the device gives frames: a device refused leaves no folder behind.
  std::unique_ptr<record::SessionRecorder> recorder;
  record::SessionRecorder::ChannelId channel = 0;
  if (!o.out.empty()) {
    record::RecorderOptions options;
    if (o.compression == "zstd") options.compression = io::McapCompression::zstd;
    auto r = record::SessionRecorder::start(o.out, options, record::software_version());
    if (!r) return fail(kCommand, r.error().message);
    recorder = std::move(r.value());
    const std::string config = capture_config_json(o);
    recorder->attach("capture.json", "application/json", clock.now_ns(),
                     std::span(reinterpret_cast<const std::uint8_t*>(config.data()), config.size()));
    channel = record::video_channel(*recorder, n.value());
  }
  int got = 0;
  std::int64_t first = 0, last = 0, last_frame_ns = clock.now_ns();
  int status = 0;
  bool told_stop = false;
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
    // A copy into the recorder's queue: the disk is written on the recorder's thread.
    if (recorder) record::record_frame(*recorder, channel, *f);
    if (auto r = sup.release(*f); !r) std::fprintf(stderr, "lapnav capture: %s\n", r.error().message.c_str());
    if (recorder && !told_stop) {
      if (auto why = recorder->stopped_why()) {
        status = fail(kCommand, *why);
        told_stop = true;
      }
    }
  }
  const auto& c = sup.counters();
  const double rate = got > 1 ? (got - 1) / (static_cast<double>(last - first) * 1e-9) : 0.0;
  std::printf("frames=%d dropped=%llu rate=%.2f fps timeouts=%llu device_losses=%llu reconnects=%llu", got,
              static_cast<unsigned long long>(c.dropped), rate, static_cast<unsigned long long>(c.timeouts),
              static_cast<unsigned long long>(c.device_losses), static_cast<unsigned long long>(c.reconnects));
  if (recorder) {
    const auto st = recorder->stop();
    const auto rc = recorder->counters();
    std::printf(" recorded=%llu record_dropped=%llu", static_cast<unsigned long long>(rc.messages),
                static_cast<unsigned long long>(rc.dropped));
    if (!st && !told_stop) status = fail(kCommand, st.error().message);
  }
  std::printf("\n");
  if (recorder && o.png && status == 0) {
    if (auto st = write_png_snapshots(recorder->path(), o.out); !st) status = fail(kCommand, st.error().message);
  }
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
  auto* out = cmd->add_option("--out", o->out, "record to this new folder (session.mcap)");
  cmd->add_flag("--png", o->png, "also write each frame as a PNG, and frames.csv, once capture ends")->needs(out);
  cmd->add_option("--compression", o->compression, "the recording's chunks: none or zstd")
      ->check(CLI::IsMember({"none", "zstd"}));
  cmd->add_flag("--list", o->list, "list devices and their formats");
  return [o, device] { return run_capture(*o, device->count() > 0); };
}

}  // namespace lapnav::app
