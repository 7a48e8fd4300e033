#include "lapnav/appliance/run_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <numbers>

#include "lapnav/appliance/frame_log.hpp"
#include "lapnav/io/png.hpp"
#include "lapnav/render/hud_layer.hpp"
#include "lapnav/render/render_target.hpp"

namespace lapnav::appliance {
namespace {

nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json spread(const core::LogHistogram& h) {
  return {{"count", h.count()},
          {"p50", number(h.quantile(0.5))},
          {"p95", number(h.quantile(0.95))},
          {"p99", number(h.quantile(0.99))},
          {"max", number(h.max())},
          {"mean", number(h.mean())}};
}

double rss_mb(const char* key) {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind(key, 0) == 0) return std::atof(line.c_str() + std::strlen(key)) / 1024.0;  // kB
  return NAN;
}

const char* ms(double v, char* buf, std::size_t n) {
  if (std::isfinite(v))
    std::snprintf(buf, n, "%.2f", v);
  else
    std::snprintf(buf, n, "--");
  return buf;
}

}  // namespace

nlohmann::json run_metrics(const SceneConfig& scene, const RunResult& run) {
  const double seconds = static_cast<double>(run.ended_ns - run.started_ns) / 1e9;
  const auto frames = static_cast<double>(run.frames);
  std::map<std::string, double> hidden;
  for (std::size_t r = 1; r < core::kHideReasons; ++r)
    if (run.frames_by_reason[r] > 0)
      hidden[std::string(core::name(static_cast<core::HideReason>(r)))] =
          static_cast<double>(run.frames_by_reason[r]) / frames;
  const std::uint64_t hidden_frames = run.frames - run.frames_by_reason[0];
  nlohmann::json m;
  m["scene"] = scene.name;
  m["frames"] = run.frames;
  m["frame_log_lost"] = run.frame_log_lost;
  m["duration_s"] = seconds;
  m["fps"] = seconds > 0 ? frames / seconds : 0;
  m["video_mode"] = run.video_mode;
  m["latency_ms"] = spread(run.stages.latency);
  m["jitter_ms"] = spread(run.stages.jitter);
  m["stages_ms"] = {{"tracker_byte_to_sample", spread(run.stages.byte_to_sample)},
                    {"sample_to_filter", spread(run.stages.sample_to_filter)},
                    {"capture_to_render_start", spread(run.stages.capture_to_render)},
                    {"render", spread(run.stages.render)},
                    {"swap", spread(run.stages.swap)},
                    {"render_period", spread(run.stages.render_period)},
                    {"tracker_sample_period", spread(run.stages.tracker_period)},
                    {"tracker_reply_period", spread(run.stages.reply_period)}};
  m["simulated"] = scene.world.has_value();
  m["overlay_error_px"] = spread(run.error_px);
  m["overlay_error_mm"] = spread(run.error_mm);
  m["overlay_error_parts_px"] = {{"tracker", spread(run.tracker_px)},
                                 {"timing", spread(run.timing_px)},
                                 {"calibration", spread(run.calibration_px)}};
  m["hidden_fraction"] = frames > 0 ? static_cast<double>(hidden_frames) / frames : 0;
  m["hidden_by_reason"] = hidden;
  m["no_video_frames"] = run.frames_by_reason[static_cast<std::size_t>(core::HideReason::no_video)];
  m["dropped_frames"] = run.capture.dropped + run.slot_overwritten;
  m["capture"] = {{"frames", run.capture.frames},
                  {"dropped_by_device", run.capture.dropped},
                  {"not_drawn", run.slot_overwritten},
                  {"timeouts", run.capture.timeouts},
                  {"device_losses", run.capture.device_losses},
                  {"reconnects", run.capture.reconnects}};
  const auto& l = run.link;
  m["tracker_link"] = {{"samples", l.samples},
                       {"replies", l.replies},
                       {"crc_errors", l.crc_errors},
                       {"malformed", l.malformed},
                       {"resyncs", l.resyncs},
                       {"timeouts", l.timeouts},
                       {"device_errors", l.device_errors},
                       {"duplicates", l.duplicates},
                       {"link_losses", l.link_losses},
                       {"reconnects", l.reconnects},
                       {"clock_suspect", l.clock_suspect}};
  const auto& c = run.filter;
  m["filter"] = {{"accepted", c.accepted},
                 {"initialised", c.initialised},
                 {"rejected_gate", c.rejected_gate},
                 {"no_pose", c.no_pose},
                 {"reinit_after_gap", c.reinit_after_gap},
                 {"reinit_after_rejections", c.reinit_after_rejections},
                 {"reacquisitions_confirmed", c.reacquisitions_confirmed},
                 {"reacquisitions_refuted", c.reacquisitions_refuted}};
  nlohmann::json noise = nlohmann::json::object();
  constexpr double kDeg = 180 / std::numbers::pi;
  for (const auto& t : run.noise) {
    const auto& learned = t.noise.learned;
    noise[t.tool] = {
        {"role", t.role},
        {"learning", t.config.learn_noise},
        {"learned_position_sigma_mm", learned.position_sigma_mm ? nlohmann::json(*learned.position_sigma_mm) : nullptr},
        {"learned_rotation_sigma_deg",
         learned.rotation_sigma_rad ? nlohmann::json(*learned.rotation_sigma_rad * kDeg) : nullptr},
        {"configured_position_sigma_mm", t.config.position_sigma_mm},
        {"configured_rotation_sigma_deg", t.config.rotation_sigma_rad * kDeg},
        {"position_ratio", t.noise.position_ratio},
        {"rotation_ratio", t.noise.rotation_ratio}};
  }
  m["tool_noise"] = noise;
  m["noise_warning_frames"] = run.noise_warning_frames;
  m["rss_mb"] = rss_mb("VmRSS:");
  m["peak_rss_mb"] = rss_mb("VmHWM:");
  m["realtime"] = {{"applied", run.realtime.applied}, {"not_applied", run.realtime.refused}};
  nlohmann::json lights = nlohmann::json::array();
  for (const auto& [t, light] : run.lights)
    lights.push_back({static_cast<double>(t - run.started_ns) / 1e9, std::string(core::name(light))});
  m["controls"] = {{"toggle_overlay", run.actions[0]}, {"cycle_layers", run.actions[1]},
                   {"capture_pose", run.actions[2]},   {"captured_poses", run.captured.size()},
                   {"status_lights", lights},          {"device_losses", run.control_device_losses}};
  m["gl"] = run.gl_description;
  m["gl_errors"] = run.gl_errors;
  if (run.volume_crop)
    m["volume_crop_voxels"] = {
        {"first", run.volume_crop->first}, {"last", run.volume_crop->last}, {"ct_size", run.ct_size}};
  return m;
}

void print_run_summary(const SceneConfig& scene, const RunResult& run, const nlohmann::json& m) {
  char a[32], b[32], c[32], d[32];
  std::printf("lapnav run: %s: %llu frames in %.1f s (%.1f fps), video %s\n", scene.name.c_str(),
              static_cast<unsigned long long>(run.frames), m["duration_s"].get<double>(), m["fps"].get<double>(),
              run.video_mode.c_str());
  std::printf("  overlay shown in %.1f %% of frames", 100 * (1 - m["hidden_fraction"].get<double>()));
  for (const auto& [reason, share] : m["hidden_by_reason"].items())
    std::printf("; hidden (%s) %.1f %%", reason.c_str(), 100 * share.get<double>());
  std::printf("\n");
  const auto value = [](const nlohmann::json& j, const char* k) { return j[k].is_null() ? NAN : j[k].get<double>(); };
  if (scene.world) {
    const auto& px = m["overlay_error_px"];
    const auto& mm = m["overlay_error_mm"];
    std::printf("  overlay error of the plan's targets: mean %s px, p95 %s px, max %s px; mean %s mm (eq. 4.17)\n",
                ms(value(px, "mean"), a, 32), ms(value(px, "p95"), b, 32), ms(value(px, "max"), c, 32),
                ms(value(mm, "mean"), d, 32));
    const auto& parts = m["overlay_error_parts_px"];
    std::printf(
        "    alone: tracker and filter %s px, video timing %s px, calibration and registration %s px (frame means)\n",
        ms(value(parts["tracker"], "mean"), a, 32), ms(value(parts["timing"], "mean"), b, 32),
        ms(value(parts["calibration"], "mean"), c, 32));
  }
  for (const auto& [label, key] : {std::pair{"latency, tracker byte to frame composed", "latency_ms"},
                                   std::pair{"render period jitter", "jitter_ms"}}) {
    const auto& h = m[key];
    std::printf("  %s: p50 %s, p95 %s, p99 %s, max %s ms\n", label, ms(value(h, "p50"), a, 32),
                ms(value(h, "p95"), b, 32), ms(value(h, "p99"), c, 32), ms(value(h, "max"), d, 32));
  }
  std::printf("  stages (p50 / p99 ms):");
  for (const auto& [stage, h] : m["stages_ms"].items())
    std::printf(" %s %s / %s;", stage.c_str(), ms(value(h, "p50"), a, 32), ms(value(h, "p99"), b, 32));
  std::printf(
      "\n  dropped frames %llu (device %llu, not drawn %llu); tracker: %llu crc errors, %llu link losses, %llu "
      "reconnects; rss %.0f MB\n",
      static_cast<unsigned long long>(m["dropped_frames"].get<std::uint64_t>()),
      static_cast<unsigned long long>(run.capture.dropped), static_cast<unsigned long long>(run.slot_overwritten),
      static_cast<unsigned long long>(run.link.crc_errors), static_cast<unsigned long long>(run.link.link_losses),
      static_cast<unsigned long long>(run.link.reconnects), value(m, "rss_mb"));
  for (const auto& t : run.noise)
    std::printf("  %s %s: %s\n", t.role.c_str(), t.tool.c_str(), core::describe(t.noise, t.config).c_str());
  if (run.noise_warning_frames > 0)
    std::printf("  the HUD warned of a noisy field on %llu frames\n",
                static_cast<unsigned long long>(run.noise_warning_frames));
  if (const auto& box = run.volume_crop) {
    double share = 1;
    for (std::size_t i = 0; i < 3; ++i)
      share *= static_cast<double>(box->last[i] - box->first[i] + 1) / static_cast<double>(run.ct_size[i]);
    std::printf(
        "  volume layer: cast through CT voxels %zu-%zu, %zu-%zu, %zu-%zu of %zu x %zu x %zu (%.0f %% of them; "
        "patient.volume_crop)\n",
        box->first[0], box->last[0], box->first[1], box->last[1], box->first[2], box->last[2], run.ct_size[0],
        run.ct_size[1], run.ct_size[2], 100 * share);
  }
  for (const auto& line : run.realtime.applied) std::printf("  real time: %s\n", line.c_str());
  for (const auto& line : run.realtime.refused) std::printf("  real time, not applied: %s\n", line.c_str());
}

core::Status write_captured_csv(const std::string& path, const RunResult& run) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return core::invalid(path + ": cannot write the file");
  std::fprintf(f, "t_capture_ns,sequence,x_mm,y_mm,z_mm,qw,qx,qy,qz,image\n");
  for (const auto& c : run.captured) {
    Eigen::Quaterniond q = c.T_field_sensor.rotation;
    if (q.w() < 0) q.coeffs() = -q.coeffs();
    const Eigen::Vector3d& t = c.T_field_sensor.translation_mm;
    std::fprintf(f, "%lld,%u,%.4f,%.4f,%.4f,%.8f,%.8f,%.8f,%.8f,%s\n", static_cast<long long>(c.t_capture_ns),
                 c.sequence, t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z(), c.image.c_str());
  }
  if (std::fclose(f) != 0) return core::invalid(path + ": writing failed");
  return {};
}

core::Status write_error_plot(const std::string& path, const std::string& frame_log, const RunResult& run) {
  const auto logged = read_logged_errors(frame_log);
  if (!logged) return logged.error();
  constexpr std::uint32_t W = 900, H = 360;
  constexpr double left = 70, right = 20, top = 20, bottom = 50;
  auto target = render::RenderTarget::create(W, H);
  if (!target) return target.error();
  auto hud = render::HudLayer::create({.pixel_height = 14}, W, H);
  if (!hud) return hud.error();
  target.value().bind();
  glClearColor(1, 1, 1, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  const double t_end = std::max(1e-3, static_cast<double>(run.ended_ns - run.started_ns) / 1e9);
  double y_max = 1;
  for (const LoggedError& r : logged.value())
    if (std::isfinite(r.max_error_px)) y_max = std::max(y_max, r.max_error_px);
  y_max = std::ceil(y_max * 1.1);
  const auto x_of = [&](double t) { return left + (W - left - right) * t / t_end; };
  const auto y_of = [&](double e) { return H - bottom - (H - top - bottom) * e / y_max; };
  const Eigen::Vector4f black{0, 0, 0, 1}, grey{0.6f, 0.6f, 0.6f, 1}, blue{0.1f, 0.3f, 0.8f, 1},
      red{0.9f, 0.15f, 0.1f, 0.35f};
  for (const LoggedError& r : logged.value()) {  // hidden frames: a red band from the axis to the top
    if (r.shown) continue;
    const double x = x_of(r.t_s);
    hud.value().draw_line({x, top}, {x, H - bottom}, 2, red);
  }
  std::optional<Eigen::Vector2d> previous;
  for (const LoggedError& r : logged.value()) {
    if (!std::isfinite(r.error_px)) {
      previous.reset();
      continue;
    }
    const Eigen::Vector2d p(x_of(r.t_s), y_of(r.error_px));
    if (previous) hud.value().draw_line(*previous, p, 1.5, blue);
    previous = p;
  }
  hud.value().draw_line({left, H - bottom}, {W - right, H - bottom}, 1, black);
  hud.value().draw_line({left, top}, {left, H - bottom}, 1, black);
  char label[64];
  for (int k = 0; k <= 4; ++k) {
    const double e = y_max * k / 4, t = t_end * k / 4;
    hud.value().draw_line({left - 5, y_of(e)}, {left, y_of(e)}, 1, black);
    std::snprintf(label, sizeof label, "%.1f", e);
    hud.value().draw_text(label, left - 45, y_of(e) + 5, black);
    hud.value().draw_line({x_of(t), H - bottom}, {x_of(t), H - bottom + 5}, 1, black);
    std::snprintf(label, sizeof label, "%.1f", t);
    hud.value().draw_text(label, x_of(t) - 12, H - bottom + 20, black);
  }
  hud.value().draw_text("overlay error, px (mean over the plan's targets in view); red: overlay hidden", left + 10,
                        top + 14, grey);
  hud.value().draw_text("run time, s", (W - 80) / 2.0, H - 10, black);
  return io::write_png_rgb(path, W, H, target.value().read_rgb8());
}

}  // namespace lapnav::appliance
