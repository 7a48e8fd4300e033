#include "lapnav/appliance/run_recording.hpp"

#include <openssl/evp.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "lapnav/record/software_version.hpp"
#include "lapnav/record/video_messages.hpp"

namespace lapnav::appliance {

namespace {

namespace fs = std::filesystem;

const record::Schema kFrameLogSchema{
    "lapnav.FrameLogRow", "jsonschema",
    R"({"type":"object","description":"one screen the unit showed: the frame log's row, docs/formats.md"})"};
const record::Schema kEventSchema{"lapnav.Event", "jsonschema",
                                  R"({"type":"object","properties":{"event":{"type":"string"}}})"};
const record::Schema kFilterSchema{
    "lapnav.FilterState", "jsonschema",
    R"({"type":"object","description":"the pose filter's outcome and state after a sample"})"};

// SHA-256 of a file, in hex; empty when it cannot be read.
std::string sha256_of(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  EVP_DigestInit_ex(ctx, EVP_sha256(), nullptr);
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    EVP_DigestUpdate(ctx, buf.data(), static_cast<std::size_t>(in.gcount()));
  }
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_DigestFinal_ex(ctx, md, &n);
  EVP_MD_CTX_free(ctx);
  std::string hex;
  char two[3];
  for (unsigned int i = 0; i < n; ++i) {
    std::snprintf(two, sizeof two, "%02x", md[i]);
    hex += two;
  }
  return hex;
}

// A file, or every file of a folder (a DICOM series), with its size and SHA-256.
nlohmann::json identity(const std::string& path) {
  nlohmann::json files = nlohmann::json::array();
  std::vector<fs::path> paths;
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    for (const auto& e : fs::directory_iterator(path, ec))
      if (e.is_regular_file()) paths.push_back(e.path());
    std::sort(paths.begin(), paths.end());
  } else {
    paths.emplace_back(path);
  }
  for (const auto& p : paths)
    files.push_back({{"file", p.string()}, {"bytes", fs::file_size(p, ec)}, {"sha256", sha256_of(p)}});
  return files;
}

// The scene's files: attached whole (small: YAML), or named by their identity (volumes).
bool is_file(const std::string& v) { return !v.empty() && v != "world" && v != "phantom"; }

}  // namespace

RunRecording::RunRecording(std::unique_ptr<record::SessionRecorder> recorder)
    : recorder_(std::move(recorder)),
      frames_(recorder_->channel(kFrameLogTopic, kFrameLogSchema, "json")),
      events_(recorder_->channel(kEventsTopic, kEventSchema, "json")),
      tracker_(*recorder_) {}

core::Result<std::unique_ptr<RunRecording>> RunRecording::start(const std::string& dir, const SceneConfig& scene,
                                                                const SceneAssets& assets, const std::string& command,
                                                                std::int64_t t_ns) {
  auto r = record::SessionRecorder::start(dir, {}, record::software_version());
  if (!r) return r.error();
  std::unique_ptr<RunRecording> rec(new RunRecording(std::move(r.value())));
  nlohmann::json attached = nlohmann::json::array();
  for (const auto& [role, file] : {std::pair{"scene", scene.path},
                                   {"tracker.config", scene.tracker_config},
                                   {"tracker.filter", scene.filter_config},
                                   {"calibration.camera", scene.camera_calibration},
                                   {"calibration.hand_eye", scene.hand_eye},
                                   {"calibration.registration", scene.registration},
                                   {"patient.label_table", scene.label_table}}) {
    if (!is_file(file)) continue;
    if (auto st = record::attach_file(rec->recorder(), file, "application/yaml", t_ns); !st) return st.error();
    attached.push_back({{"role", role}, {"identity", identity(file)}});
  }
  nlohmann::json volumes = nlohmann::json::object();
  if (is_file(scene.ct))
    volumes["ct"] = {{"path", scene.ct}, {"description", assets.ct_description}, {"files", identity(scene.ct)}};
  if (is_file(scene.labels)) volumes["labels"] = {{"path", scene.labels}, {"files", identity(scene.labels)}};
  const std::string session = nlohmann::json{
      {"software", record::software_version()},
      {"command", command},
      {"scene", scene.path},
      {"time_offset_ns", scene.time_offset_ns},
      {"camera_sensor", scene.camera_sensor},
      {"instrument", scene.instrument},
      {"attached", attached},
      {"volumes", volumes}}.dump(2);
  rec->recorder().attach("session.json", "application/json", t_ns,
                         std::span(reinterpret_cast<const std::uint8_t*>(session.data()), session.size()));
  return rec;
}

void RunRecording::open_video(const camera::Negotiated& mode) { video_ = record::video_channel(*recorder_, mode); }

void RunRecording::frame(const camera::Frame& f) {
  if (video_ != 0) record::record_frame(*recorder_, video_, f);
}

void RunRecording::sample(const core::ToolSample& s) { tracker_.sample(s); }

void RunRecording::filtered(std::string_view tool, const core::TrackingUpdate& u, std::int64_t t_receive_ns) {
  FilterChannel* channel = nullptr;
  for (auto& c : filters_)
    if (c.channel != 0 && c.tool == tool) channel = &c;
  for (auto& c : filters_)
    if (!channel && c.channel == 0) {
      c.tool = tool;
      c.channel = recorder_->channel(std::string(kFilterTopicPrefix) + c.tool, kFilterSchema, "json");
      channel = &c;
    }
  if (!channel) return;
  char text[512];
  int n = std::snprintf(text, sizeof text, R"({"t_ns":%lld,"tool":"%.*s","outcome":"%.*s")",
                        static_cast<long long>(u.t_ns), static_cast<int>(tool.size()), tool.data(),
                        static_cast<int>(core::to_string(u.outcome).size()), core::to_string(u.outcome).data());
  if (u.has_state) {
    const core::FilteredPose& p = u.state;
    const Eigen::Vector3d& x = p.T_field_sensor.translation_mm;
    const Eigen::Quaterniond& q = p.T_field_sensor.rotation;
    n += std::snprintf(text + n, sizeof text - n,
                       R"(,"x_mm":%.3f,"y_mm":%.3f,"z_mm":%.3f,"qw":%.6f,"qx":%.6f,"qy":%.6f,"qz":%.6f,)"
                       R"("vx_mm_s":%.2f,"vy_mm_s":%.2f,"vz_mm_s":%.2f,"position_sigma_mm":%.4f,)"
                       R"("rotation_sigma_rad":%.6f)",
                       x.x(), x.y(), x.z(), q.w(), q.x(), q.y(), q.z(), p.velocity_mm_s.x(), p.velocity_mm_s.y(),
                       p.velocity_mm_s.z(), p.position_sigma_mm, p.rotation_sigma_rad);
  }
  n += std::snprintf(text + n, sizeof text - n, "}");
  recorder_->record(channel->channel, channel->sequence++, u.t_ns, t_receive_ns,
                    std::span(reinterpret_cast<const std::uint8_t*>(text), static_cast<std::size_t>(n)));
}

void RunRecording::event(std::int64_t t_ns, const char* json, int length) {
  recorder_->record(events_, event_sequence_++, t_ns, t_ns,
                    std::span(reinterpret_cast<const std::uint8_t*>(json), static_cast<std::size_t>(length)));
}

void RunRecording::device_state(std::int64_t t_ns, const char* device, bool up, const char* losses_key,
                                std::uint64_t losses, std::uint64_t reconnects) {
  char text[192];
  const int n = std::snprintf(text, sizeof text, R"({"event":"%s","up":%s,"%s":%llu,"reconnects":%llu})", device,
                              up ? "true" : "false", losses_key, static_cast<unsigned long long>(losses),
                              static_cast<unsigned long long>(reconnects));
  event(t_ns, text, n);
}

void RunRecording::link(const emtracker::LinkCounters& c, bool up, std::int64_t t_ns) {
  if (have_link_ && up == link_up_ && c.link_losses == link_losses_ && c.reconnects == reconnects_) return;
  have_link_ = true;
  link_up_ = up, link_losses_ = c.link_losses, reconnects_ = c.reconnects;
  device_state(t_ns, "tracker_link", up, "link_losses", c.link_losses, c.reconnects);
}

void RunRecording::video(const camera::CaptureCounters& c, bool up, std::int64_t t_ns) {
  if (up == video_up_ && c.device_losses == video_losses_ && c.reconnects == video_reconnects_) return;
  video_up_ = up, video_losses_ = c.device_losses, video_reconnects_ = c.reconnects;
  device_state(t_ns, "video_device", up, "device_losses", c.device_losses, c.reconnects);
}

void RunRecording::controls(const std::array<std::uint32_t, core::kControlActions>& actions, std::int64_t t_ns) {
  for (std::size_t a = 0; a < actions.size(); ++a)
    for (; actions_[a] < actions[a]; ++actions_[a]) {
      const std::string_view what = core::name(static_cast<core::ControlAction>(a));
      char text[96];
      const int n = std::snprintf(text, sizeof text, R"({"event":"control","action":"%.*s","count":%u})",
                                  static_cast<int>(what.size()), what.data(), actions_[a] + 1);
      event(t_ns, text, n);
    }
}

void RunRecording::screen(const FrameRecord& r) {
  char text[640];
  auto num = [](double v, char* out, std::size_t size) {
    if (std::isnan(v)) {
      std::snprintf(out, size, "null");
    } else {
      std::snprintf(out, size, "%.3f", v);
    }
  };
  char f[10][24];
  const double values[10] = {r.pose_age_ms, r.sensor_mm[0], r.sensor_mm[1], r.sensor_mm[2], r.error_px,
                             r.error_mm,    r.max_error_px, r.tracker_px,   r.timing_px,    r.calibration_px};
  for (int i = 0; i < 10; ++i) num(values[i], f[i], sizeof f[i]);
  const std::string_view reason = core::name(r.reason);
  const int n = std::snprintf(
      text, sizeof text,
      R"({"t_composed_ns":%lld,"t_capture_ns":%lld,"sequence":%u,"video":%s,"shown":%s,"reason":"%.*s","layers":%u,)"
      R"("pose_age_ms":%s,"sensor_x_mm":%s,"sensor_y_mm":%s,"sensor_z_mm":%s,"error_px":%s,"error_mm":%s,)"
      R"("max_error_px":%s,"tracker_px":%s,"timing_px":%s,"calibration_px":%s})",
      static_cast<long long>(r.t_composed_ns), static_cast<long long>(r.t_capture_ns), r.sequence,
      r.video ? "true" : "false", r.reason == core::HideReason::none ? "true" : "false",
      static_cast<int>(reason.size()), reason.data(), r.layers, f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8],
      f[9]);
  recorder_->record(frames_, frame_log_sequence_++, r.t_composed_ns, r.t_capture_ns,
                    std::span(reinterpret_cast<const std::uint8_t*>(text), static_cast<std::size_t>(n)));
  if (have_screen_ && r.reason == reason_) return;
  have_screen_ = true;
  reason_ = r.reason;
  char e[128];
  const int m = std::snprintf(e, sizeof e, R"({"event":"overlay","shown":%s,"reason":"%.*s"})",
                              r.reason == core::HideReason::none ? "true" : "false", static_cast<int>(reason.size()),
                              reason.data());
  event(r.t_composed_ns, e, m);
}

core::Status RunRecording::stop() { return recorder_->stop(); }

}  // namespace lapnav::appliance
