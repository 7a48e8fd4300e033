#include "lapnav/appliance/scene_config.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>

#include "lapnav/appliance/yaml_fields.hpp"
#include "lapnav/render/volume_image.hpp"
#include "lapnav/sim/sim_controls.hpp"

namespace lapnav::appliance {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

struct SceneReader {
  const std::string& path;
  std::filesystem::path folder;

  core::Result<YAML::Node> map(const YAML::Node& parent, const char* key, const std::string& name,
                               const std::set<std::string>& keys, bool required) const {
    const YAML::Node n = parent[key];
    if (!n) {
      if (required) return config_error(path, parent.Mark(), name, "missing");
      return YAML::Node(YAML::NodeType::Map);
    }
    if (!n.IsMap()) return config_error(path, n.Mark(), name, "expected a mapping");
    if (auto s = check_keys(path, n, name, keys); !s) return s.error();
    return n;
  }
  // A file the scene names: relative to the scene's folder; "world" and "phantom" pass as they are.
  core::Status file(const YAML::Node& s, const std::string& sec, const char* key, std::string& out,
                    bool may_be_simulated) const {
    LAPNAV_TRY(read(path, s, sec, key, out, "a path"));
    if (out.empty() || (may_be_simulated && (out == "world" || out == "phantom"))) return {};
    const std::filesystem::path p =
        std::filesystem::path(out).is_absolute() ? std::filesystem::path(out) : folder / out;
    if (!std::filesystem::exists(p))
      return config_error(path, s[key].Mark(), sec + "." + key, "no such file: " + p.string());
    out = p.string();
    return {};
  }
  core::Status ms(const YAML::Node& s, const std::string& sec, const char* key, std::int64_t& out_ns, double lo,
                  double hi) const {
    double ms = static_cast<double>(out_ns) / 1e6;
    char expected[64];
    std::snprintf(expected, sizeof expected, "a time from %g to %g ms", lo, hi);
    LAPNAV_TRY(read_in_range(path, s, sec, key, ms, lo, hi, expected));
    out_ns = static_cast<std::int64_t>(ms * 1e6);
    return {};
  }
};

core::Status read_world(const SceneReader& r, const YAML::Node& n, SceneConfig& scene) {
  SceneWorld w;
  const std::string& path = r.path;
  double seed = 1;
  LAPNAV_TRY(read_in_range(path, n, "world", "seed", seed, 0, 1e15, "a whole number"));
  w.world.seed = static_cast<std::uint64_t>(seed);
  std::string phantom = "coarse";
  LAPNAV_TRY(read(path, n, "world", "phantom", phantom, "coarse or full"));
  if (phantom != "coarse" && phantom != "full")
    return config_error(path, n["phantom"].Mark(), "world.phantom", "expected coarse or full");
  w.coarse_phantom = phantom == "coarse";
  LAPNAV_TRY(read_pose(path, n, "world", "T_field_ct", w.world.T_field_ct));
  LAPNAV_TRY(read_pose(path, n, "world", "T_sensor_camera", w.world.T_sensor_camera));
  auto breathing = r.map(n, "breathing", "world.breathing", {"amplitude_mm", "period_s"}, false);
  if (!breathing) return breathing.error();
  LAPNAV_TRY(read_in_range(path, breathing.value(), "world.breathing", "amplitude_mm", w.world.breathing_amplitude_mm,
                           0, 50, "0 to 50 mm"));
  LAPNAV_TRY(read_in_range(path, breathing.value(), "world.breathing", "period_s", w.world.breathing_period_s, 1, 30,
                           "1 to 30 s"));
  auto lens = r.map(n, "lens", "world.lens", {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"}, true);
  if (!lens) return lens.error();
  core::CameraModel& c = w.world.lens;
  c.width = scene.width, c.height = scene.height;
  for (auto [key, slot] : {std::pair{"fx", &c.fx}, std::pair{"fy", &c.fy}})
    LAPNAV_TRY(read_in_range(path, lens.value(), "world.lens", key, *slot, 1, 1e5, "a focal length of 1 to 1e5 px"));
  for (auto [key, slot] : {std::pair{"cx", &c.cx}, std::pair{"cy", &c.cy}})
    LAPNAV_TRY(
        read_in_range(path, lens.value(), "world.lens", key, *slot, -1e4, 1e4, "a principal point within 1e4 px"));
  for (auto [key, slot] : {std::pair{"k1", &c.k1}, std::pair{"k2", &c.k2}, std::pair{"p1", &c.p1},
                           std::pair{"p2", &c.p2}, std::pair{"k3", &c.k3}})
    LAPNAV_TRY(read_in_range(path, lens.value(), "world.lens", key, *slot, -10, 10, "a coefficient from -10 to 10"));
  auto noise = r.map(n, "tracker_noise", "world.tracker_noise", {"position_sigma_mm", "rotation_sigma_deg"}, false);
  if (!noise) return noise.error();
  double rot_deg = w.tracker_noise.rotation_sigma_rad / kDeg;
  LAPNAV_TRY(read_in_range(path, noise.value(), "world.tracker_noise", "position_sigma_mm",
                           w.tracker_noise.position_sigma_mm, 0, 10, "0 to 10 mm"));
  LAPNAV_TRY(read_in_range(path, noise.value(), "world.tracker_noise", "rotation_sigma_deg", rot_deg, 0, 10,
                           "0 to 10 degrees"));
  w.tracker_noise.rotation_sigma_rad = rot_deg * kDeg;
  auto video = r.map(
      n, "video", "world.video",
      {"timestamp_jitter_us", "drop_probability", "late_probability", "late_ms", "unplug_after_s", "replug_after_s"},
      false);
  if (!video) return video.error();
  sim::SimCaptureConfig& v = w.video;
  const YAML::Node& vn = video.value();
  LAPNAV_TRY(
      read_in_range(path, vn, "world.video", "timestamp_jitter_us", v.timestamp_jitter_us, 0, 1e5, "0 to 1e5 us"));
  LAPNAV_TRY(read_in_range(path, vn, "world.video", "drop_probability", v.drop_probability, 0, 1, "a probability"));
  LAPNAV_TRY(read_in_range(path, vn, "world.video", "late_probability", v.late_probability, 0, 1, "a probability"));
  LAPNAV_TRY(read_in_range(path, vn, "world.video", "late_ms", v.late_ms, 0, 1e4, "0 to 1e4 ms"));
  LAPNAV_TRY(
      read_in_range(path, vn, "world.video", "unplug_after_s", v.unplug_after_s, -1, 1e6, "seconds (-1: never)"));
  LAPNAV_TRY(read_in_range(path, vn, "world.video", "replug_after_s", v.replug_after_s, 0, 1e6, "seconds"));
  v.seed = w.world.seed;
  v.timestamp_end_of_frame = false;
  auto error =
      r.map(n, "calibration_error", "world.calibration_error",
            {"seed", "hand_eye_mm", "hand_eye_deg", "registration_mm", "registration_deg", "focal_percent"}, false);
  if (!error) return error.error();
  CalibrationError& e = w.calibration_error;
  const YAML::Node& en = error.value();
  double error_seed = 1;
  LAPNAV_TRY(read_in_range(path, en, "world.calibration_error", "seed", error_seed, 0, 1e15, "a whole number"));
  e.seed = static_cast<std::uint64_t>(error_seed);
  for (auto [key, slot] : {std::pair{"hand_eye_mm", &e.hand_eye_mm}, std::pair{"registration_mm", &e.registration_mm}})
    LAPNAV_TRY(read_in_range(path, en, "world.calibration_error", key, *slot, 0, 100, "0 to 100 mm"));
  for (auto [key, slot] :
       {std::pair{"hand_eye_deg", &e.hand_eye_deg}, std::pair{"registration_deg", &e.registration_deg}})
    LAPNAV_TRY(read_in_range(path, en, "world.calibration_error", key, *slot, 0, 45, "0 to 45 degrees"));
  LAPNAV_TRY(read_in_range(path, en, "world.calibration_error", "focal_percent", e.focal_percent, 0, 50, "0 to 50 %"));
  scene.world = w;
  return {};
}

core::Status read_action(const std::string& path, const YAML::Node& n, const std::string& field,
                         core::ControlAction& out) {
  const std::string v = n.IsScalar() ? n.as<std::string>() : "";
  for (auto a :
       {core::ControlAction::toggle_overlay, core::ControlAction::cycle_layers, core::ControlAction::capture_pose})
    if (core::name(a) == v) return (out = a, core::Status{});
  return config_error(path, n.Mark(), field,
                      "'" + v + "' is not an action (toggle_overlay, cycle_layers, capture_pose)");
}

// A simulated control's script parses; a real device has none.
core::Status check_script(const SceneReader& r, const YAML::Node& n, const std::string& sec, const std::string& device,
                          const std::string& script) {
  if (device.empty()) return config_error(r.path, n.Mark(), sec + ".device", "missing");
  if (device != "sim") {
    if (!script.empty())
      return config_error(r.path, n["script"].Mark(), sec + ".script",
                          "only a simulated device (device: sim) has a script");
    return {};
  }
  if (auto steps = sim::parse_input_script(script); !steps)
    return config_error(r.path, n["script"] ? n["script"].Mark() : n.Mark(), sec + ".script", steps.error().message);
  return {};
}

core::Status read_controls(const SceneReader& r, const YAML::Node& root, SceneConfig& scene) {
  const std::string& path = r.path;
  auto c = r.map(root, "controls", "controls", {"debounce_ms", "foot_switch", "gpio"}, false);
  if (!c) return c.error();
  LAPNAV_TRY(r.ms(c.value(), "controls", "debounce_ms", scene.controls.debounce_ns, 0, 500));
  if (c.value()["foot_switch"]) {
    auto f = r.map(c.value(), "foot_switch", "controls.foot_switch", {"device", "script", "pedals"}, true);
    if (!f) return f.error();
    FootSwitchConfig foot;
    LAPNAV_TRY(read(path, f.value(), "controls.foot_switch", "device", foot.device, "sim or hid:VVVV:PPPP"));
    LAPNAV_TRY(read(path, f.value(), "controls.foot_switch", "script", foot.script, "SECONDS:HEXMASK,..."));
    LAPNAV_TRY(check_script(r, f.value(), "controls.foot_switch", foot.device, foot.script));
    const YAML::Node pedals = f.value()["pedals"];
    if (!pedals || !pedals.IsMap())
      return config_error(path, f.value().Mark(), "controls.foot_switch.pedals", "expected {HEXMASK: action, ...}");
    for (const auto& kv : pedals) {
      core::ControlBinding b;
      const std::string mask = kv.first.as<std::string>();
      char* end = nullptr;
      b.inputs = static_cast<std::uint32_t>(std::strtoul(mask.c_str(), &end, 16));
      if (mask.empty() || *end != '\0' || b.inputs == 0 || b.inputs > 0xFF)
        return config_error(path, kv.first.Mark(), "controls.foot_switch.pedals",
                            "'" + mask + "' is not a pedal mask (hex, 01 to FF)");
      LAPNAV_TRY(read_action(path, kv.second, "controls.foot_switch.pedals." + mask, b.action));
      foot.pedals.push_back(b);
    }
    scene.controls.foot_switch = foot;
  }
  if (c.value()["gpio"]) {
    auto g = r.map(c.value(), "gpio", "controls.gpio", {"device", "script", "buttons", "leds"}, true);
    if (!g) return g.error();
    GpioConfig gpio;
    LAPNAV_TRY(read(path, g.value(), "controls.gpio", "device", gpio.device, "sim or a GPIO chip (gpiochip0)"));
    LAPNAV_TRY(read(path, g.value(), "controls.gpio", "script", gpio.script, "SECONDS:HEXMASK,..."));
    LAPNAV_TRY(check_script(r, g.value(), "controls.gpio", gpio.device, gpio.script));
    const auto line_of = [&](const YAML::Node& key, const std::string& field, unsigned& out) -> core::Status {
      const std::string v = key.as<std::string>();
      char* end = nullptr;
      const unsigned long line = std::strtoul(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || line > 1023)
        return config_error(path, key.Mark(), field, "'" + v + "' is not a line number");
      out = static_cast<unsigned>(line);
      return {};
    };
    if (const YAML::Node buttons = g.value()["buttons"]) {
      if (!buttons.IsMap())
        return config_error(path, buttons.Mark(), "controls.gpio.buttons", "expected {LINE: action, ...}");
      for (const auto& kv : buttons) {
        unsigned line = 0;
        LAPNAV_TRY(line_of(kv.first, "controls.gpio.buttons", line));
        core::ControlBinding b{1u << gpio.button_lines.size(), core::ControlAction::toggle_overlay};
        LAPNAV_TRY(read_action(path, kv.second, "controls.gpio.buttons." + std::to_string(line), b.action));
        gpio.button_lines.push_back(line);
        gpio.buttons.push_back(b);
      }
    }
    if (const YAML::Node leds = g.value()["leds"]) {
      if (!leds.IsMap())
        return config_error(path, leds.Mark(), "controls.gpio.leds", "expected {ok: LINE, warning: LINE, fault: LINE}");
      LAPNAV_TRY(check_keys(path, leds, "controls.gpio.leds", {"ok", "warning", "fault"}));
      for (auto light : {core::StatusLight::ok, core::StatusLight::warning, core::StatusLight::fault}) {
        const YAML::Node n = leds[std::string(core::name(light))];
        if (!n) continue;
        unsigned line = 0;
        LAPNAV_TRY(line_of(n, "controls.gpio.leds." + std::string(core::name(light)), line));
        gpio.led_lines.push_back(line);
        gpio.leds.push_back(light);
      }
    }
    scene.controls.gpio = gpio;
  }
  return {};
}

core::Status read_layers(const std::string& path, const YAML::Node& root, SceneConfig& s) {
  const YAML::Node n = root["layers"];
  if (!n || !n.IsSequence() || n.size() == 0)
    return config_error(path, n ? n.Mark() : root.Mark(), "layers",
                        "expected a list of video, volume, labels, tools, hud");
  for (const auto& item : n) {
    const std::string name = item.IsScalar() ? item.as<std::string>() : "";
    bool* slot = name == "video"    ? &s.video_layer
                 : name == "volume" ? &s.volume_layer
                 : name == "labels" ? &s.label_layer
                 : name == "tools"  ? &s.tools_layer
                 : name == "hud"    ? &s.hud_layer
                                    : nullptr;
    if (!slot)
      return config_error(path, item.Mark(), "layers",
                          "'" + name + "' is not a layer (video, volume, labels, tools, hud)");
    *slot = true;
  }
  if (s.tools_layer && !s.hud_layer)
    return config_error(path, n.Mark(), "layers", "tools are drawn by the HUD layer: list hud too");
  return {};
}

core::Status read_openigtlink(const SceneReader& r, const YAML::Node& n, SceneConfig& scene) {
  const std::string& path = r.path;
  IgtlSettings o;
  igtl::ServerConfig& c = o.server;
  LAPNAV_TRY(read(path, n, "openigtlink", "bind", c.bind, "an IPv4 address (127.0.0.1)"));
  double port = c.port;
  LAPNAV_TRY(read_in_range(path, n, "openigtlink", "port", port, 1, 65535, "a TCP port, 1 to 65535"));
  c.port = static_cast<int>(port);
  LAPNAV_TRY(read(path, n, "openigtlink", "allow_remote", c.allow_remote, "true or false"));
  double clients = c.max_clients;
  LAPNAV_TRY(read_in_range(path, n, "openigtlink", "max_clients", clients, 1, 64, "1 to 64 clients"));
  c.max_clients = static_cast<int>(clients);
  LAPNAV_TRY(r.ms(n, "openigtlink", "stall_timeout_ms", c.stall_timeout_ns, 100, 60000));
  LAPNAV_TRY(
      read_in_range(path, n, "openigtlink", "image_hz", c.image_hz, 0, 240, "0 (no IMAGE) to 240 images a second"));
  std::string format = "rgb";
  LAPNAV_TRY(read(path, n, "openigtlink", "image_format", format, "rgb or grey"));
  if (format != "rgb" && format != "grey")
    return config_error(path, n["image_format"].Mark(), "openigtlink.image_format", "expected rgb or grey");
  c.image_channels = format == "rgb" ? 3 : 1;
  LAPNAV_TRY(read_in_range(path, n, "openigtlink", "image_depth_mm", o.image_depth_mm, 1, 10000, "1 to 10000 mm"));
  LAPNAV_TRY(read(path, n, "openigtlink", "image_undistorted", o.image_undistorted, "true or false"));
  if (auto s = igtl::check_config(c); !s) return config_error(path, n.Mark(), "openigtlink", s.error().message);
  scene.openigtlink = o;
  return {};
}

}  // namespace

core::Result<SceneConfig> load_scene(const std::string& path) {
  auto loaded = load_yaml(path, "scene");
  if (!loaded) return loaded.error();
  const YAML::Node root = loaded.value();
  if (!root.IsMap()) return config_error(path, root.Mark(), "scene", "expected a mapping of sections");
  LAPNAV_TRY(check_keys(path, root, "scene",
                        {"name", "tracker", "video", "calibration", "patient", "layers", "safety", "realtime",
                         "controls", "record", "openigtlink", "world"}));
  SceneConfig s;
  s.path = path;
  const SceneReader r{path, std::filesystem::path(path).parent_path()};
  LAPNAV_TRY(read(path, root, "scene", "name", s.name, "a name"));
  LAPNAV_TRY(read(path, root, "scene", "record", s.record_folder, "a folder the runs' recordings go into"));
  if (!s.record_folder.empty() && std::filesystem::path(s.record_folder).is_relative())
    s.record_folder = (std::filesystem::path(path).parent_path() / s.record_folder).string();

  auto tracker = r.map(root, "tracker", "tracker",
                       {"device", "config", "camera_sensor", "instrument", "filter", "time_offset_ms"}, true);
  if (!tracker) return tracker.error();
  const YAML::Node& t = tracker.value();
  LAPNAV_TRY(read(path, t, "tracker", "device", s.tracker_device, "a device (sim:aurora, serial:/dev/ttyUSB0, ...)"));
  if (s.tracker_device.empty()) return config_error(path, t.Mark(), "tracker.device", "missing");
  LAPNAV_TRY(r.file(t, "tracker", "config", s.tracker_config, false));
  LAPNAV_TRY(read(path, t, "tracker", "camera_sensor", s.camera_sensor, "a port handle (0A) or bird (bird1)"));
  LAPNAV_TRY(read(path, t, "tracker", "instrument", s.instrument, "a port handle (0B) or bird (bird2)"));
  LAPNAV_TRY(r.file(t, "tracker", "filter", s.filter_config, false));
  LAPNAV_TRY(r.ms(t, "tracker", "time_offset_ms", s.time_offset_ns, -1000, 1000));

  auto video = r.map(root, "video", "video", {"device", "format", "size", "fps"}, true);
  if (!video) return video.error();
  const YAML::Node& v = video.value();
  LAPNAV_TRY(read(path, v, "video", "device", s.video_device, "a device (sim:scene, /dev/video0)"));
  if (s.video_device.empty()) return config_error(path, v.Mark(), "video.device", "missing");
  LAPNAV_TRY(read(path, v, "video", "format", s.video_format, "a four-character code (YUYV, UYVY, NV12, RGB3, BGR3)"));
  std::string size = std::to_string(s.width) + "x" + std::to_string(s.height);
  LAPNAV_TRY(read(path, v, "video", "size", size, "WIDTHxHEIGHT"));
  unsigned w = 0, h = 0;
  char tail = 0;
  if (std::sscanf(size.c_str(), "%ux%u%c", &w, &h, &tail) != 2 || w < 16 || h < 16 || w > 7680 || h > 4320)
    return config_error(path, v["size"].Mark(), "video.size", "expected WIDTHxHEIGHT, 16x16 to 7680x4320");
  s.width = w, s.height = h;
  LAPNAV_TRY(read_in_range(path, v, "video", "fps", s.fps, 1, 240, "1 to 240 frames per second"));

  auto calibration =
      r.map(root, "calibration", "calibration", {"camera", "hand_eye", "registration", "temporal"}, false);
  if (!calibration) return calibration.error();
  LAPNAV_TRY(r.file(calibration.value(), "calibration", "camera", s.camera_calibration, true));
  LAPNAV_TRY(r.file(calibration.value(), "calibration", "hand_eye", s.hand_eye, true));
  LAPNAV_TRY(r.file(calibration.value(), "calibration", "registration", s.registration, true));
  std::string temporal;  // lapnav calibrate temporal's file: the offset instead of tracker.time_offset_ms
  LAPNAV_TRY(r.file(calibration.value(), "calibration", "temporal", temporal, false));
  if (!temporal.empty()) {
    if (t["time_offset_ms"])
      return config_error(path, t["time_offset_ms"].Mark(), "tracker.time_offset_ms",
                          "given twice: calibration.temporal has the offset");
    auto file = load_yaml(temporal, "video_to_tracker_offset_ms");
    if (!file) return file.error();
    if (!file.value()["video_to_tracker_offset_ms"])
      return config_error(temporal, file.value().Mark(), "video_to_tracker_offset_ms",
                          "missing (lapnav calibrate temporal writes it)");
    double offset_ms = 0;
    LAPNAV_TRY(read_in_range(temporal, file.value(), "temporal", "video_to_tracker_offset_ms", offset_ms, -1000, 1000,
                             "-1000 to 1000 ms"));
    s.time_offset_ns = static_cast<std::int64_t>(offset_ms * 1e6);
  }

  auto patient =
      r.map(root, "patient", "patient",
            {"ct", "labels", "label_table", "show", "triangle_budget", "volume_ray_spacing_px", "volume_crop"}, false);
  if (!patient) return patient.error();
  const YAML::Node& p = patient.value();
  LAPNAV_TRY(r.file(p, "patient", "ct", s.ct, true));
  LAPNAV_TRY(r.file(p, "patient", "labels", s.labels, true));
  LAPNAV_TRY(r.file(p, "patient", "label_table", s.label_table, false));
  LAPNAV_TRY(read(path, p, "patient", "show", s.shown_labels, "a list of label names"));
  LAPNAV_TRY(read(path, p, "patient", "volume_crop", s.volume_crop_labels, "a list of label names"));
  if (!s.volume_crop_labels.empty() && s.labels.empty())
    return config_error(path, p["volume_crop"].Mark(), "patient.volume_crop",
                        "needs patient.labels, the label map its names are in");
  double budget = static_cast<double>(s.triangle_budget);
  LAPNAV_TRY(read_in_range(path, p, "patient", "triangle_budget", budget, 100, 1e7, "100 to 1e7 triangles per label"));
  s.triangle_budget = static_cast<std::size_t>(budget);
  const std::string spacing_expected = "a whole number of pixels from 1 to " +
                                       std::to_string(render::VolumeImage::max_spacing_px) +
                                       " (between the volume layer's rays)";
  LAPNAV_TRY(read(path, p, "patient", "volume_ray_spacing_px", s.volume_ray_spacing_px, spacing_expected.c_str()));
  if (s.volume_ray_spacing_px < 1 || s.volume_ray_spacing_px > render::VolumeImage::max_spacing_px)
    return config_error(path, p["volume_ray_spacing_px"].Mark(), "patient.volume_ray_spacing_px",
                        "expected " + spacing_expected);

  LAPNAV_TRY(read_layers(path, root, s));

  auto safety = r.map(root, "safety", "safety", {"max_pose_age_ms", "max_rms_mm", "video_timeout_ms"}, false);
  if (!safety) return safety.error();
  LAPNAV_TRY(r.ms(safety.value(), "safety", "max_pose_age_ms", s.gate.max_pose_age_ns, 1, 1000));
  LAPNAV_TRY(
      read_in_range(path, safety.value(), "safety", "max_rms_mm", s.gate.max_rms_mm, 0.01, 100, "0.01 to 100 mm"));
  LAPNAV_TRY(r.ms(safety.value(), "safety", "video_timeout_ms", s.video_timeout_ns, 10, 10000));

  auto realtime = r.map(root, "realtime", "realtime", {"fifo", "lock_memory", "cpu_dma_latency"}, false);
  if (!realtime) return realtime.error();
  LAPNAV_TRY(read(path, realtime.value(), "realtime", "fifo", s.fifo, "true or false"));
  LAPNAV_TRY(read(path, realtime.value(), "realtime", "lock_memory", s.lock_memory, "true or false"));
  LAPNAV_TRY(read(path, realtime.value(), "realtime", "cpu_dma_latency", s.cpu_dma_latency, "true or false"));

  LAPNAV_TRY(read_controls(r, root, s));
  if (root["openigtlink"]) {
    auto igtl = r.map(root, "openigtlink", "openigtlink",
                      {"bind", "port", "allow_remote", "max_clients", "stall_timeout_ms", "image_hz", "image_format",
                       "image_depth_mm", "image_undistorted"},
                      true);
    if (!igtl) return igtl.error();
    LAPNAV_TRY(read_openigtlink(r, igtl.value(), s));
  }

  if (root["world"]) {
    auto world = r.map(root, "world", "world",
                       {"seed", "phantom", "T_field_ct", "T_sensor_camera", "breathing", "lens", "tracker_noise",
                        "video", "calibration_error"},
                       true);
    if (!world) return world.error();
    LAPNAV_TRY(read_world(r, world.value(), s));
  }
  // What needs the world must have one.
  const bool simulated_parts = s.video_device == "sim:scene" || s.camera_calibration == "world" ||
                               s.hand_eye == "world" || s.registration == "world" || s.ct == "phantom" ||
                               s.labels == "phantom";
  if (simulated_parts && !s.world)
    return config_error(path, root.Mark(), "world",
                        "sim:scene, 'world' calibrations and the 'phantom' patient need a world: section");
  for (auto [name, value] :
       {std::pair{"calibration.camera", &s.camera_calibration}, std::pair{"calibration.hand_eye", &s.hand_eye},
        std::pair{"calibration.registration", &s.registration}}) {
    if (value->empty() && (s.volume_layer || s.label_layer))
      return config_error(path, root.Mark(), name, "missing: the overlay's layers need it (a file, or world)");
  }
  if ((s.volume_layer && s.ct.empty()) || (s.label_layer && s.labels.empty()))
    return config_error(path, root.Mark(), "patient",
                        "the volume layer needs patient.ct and the label layer patient.labels");
  if (!s.labels.empty() && s.labels != "phantom" && s.label_table.empty())
    return config_error(path, root.Mark(), "patient.label_table", "a label map file needs its label table");
  return s;
}

}  // namespace lapnav::appliance
