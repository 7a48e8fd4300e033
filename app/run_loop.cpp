#include "run_loop.hpp"

#include <GLES3/gl3.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <semaphore>
#include <string_view>
#include <thread>

#include "lapnav/camera/capture_supervisor.hpp"
#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/core/pipeline/latest_slot.hpp"
#include "lapnav/core/volume/nearest_surface.hpp"
#include "lapnav/hal/systemd_notify.hpp"
#include "lapnav/io/png.hpp"
#include "lapnav/render/render_target.hpp"
#include "lapnav/render/scene.hpp"
#include "run_controls.hpp"
#include "run_devices.hpp"
#include "tracker_link.hpp"

namespace lapnav::app {
namespace {

core::Error refuse(const std::string& why) { return core::Error{core::ErrorKind::invalid_argument, why}; }

// The overlay's tools: the instrument's tip and shaft in CT space, and the nearest shown
// structure's closest point.
struct ToolState {
  std::optional<render::ToolDrawing> drawing;
  std::string_view nearest;  // the nearest structure's name, one of the scene's meshes'
  double distance_mm = NAN;
};

ToolState instrument_drawing(const core::PoseAnswer& answer, const SceneAssets& assets) {
  ToolState t;
  if (!answer.ok() || answer.pose.flags) return t;
  const core::Pose T_ct_instrument = assets.T_field_ct.inverse() * answer.pose.T_field_sensor;
  render::ToolDrawing d;
  d.tip_mm = T_ct_instrument.translation_mm;
  d.shaft_direction = T_ct_instrument.rotation * Eigen::Vector3d::UnitZ();
  for (const NamedMesh& m : assets.meshes) {
    const auto p = core::nearest_surface_point(m.mesh.mesh, d.tip_mm);
    if (!p) continue;
    if (!(p->distance_mm >= t.distance_mm)) {
      t.distance_mm = p->distance_mm;
      t.nearest = m.name;
      d.nearest_mm = p->point_mm;
    }
  }
  t.drawing = d;
  return t;
}

// The HUD's texts are assigned in place (no allocation once their strings have grown to fit).
void fill_hud(render::HudState& hud, const core::OverlayDecision& decision, const ToolState& tool, const SceneConfig& scene) {
  hud.overlay_shown = decision.shown();
  hud.tracking.assign(decision.shown() ? "tracking" : core::describe(decision.reason).substr(0, 24));
  hud.hidden_because.clear();
  if (!decision.shown()) hud.hidden_because.assign(core::describe(decision.reason));
  if (decision.reason == core::HideReason::pose_stale && std::isfinite(decision.pose_age_ms)) {
    char numbers[64];
    std::snprintf(numbers, sizeof numbers, " (%ld ms, limit %lld ms)", static_cast<long>(decision.pose_age_ms),
                  static_cast<long long>(scene.gate.max_pose_age_ns / 1'000'000));
    hud.hidden_because.append(numbers);
  }
  hud.pose_age_ms = decision.pose_age_ms;
  hud.tip_nearest.assign(!scene.tools_layer ? "" : tool.nearest.empty() ? "no instrument" : tool.nearest);
  hud.tip_distance_mm = tool.distance_mm;
}

// The offscreen target into the window (the labels' depth sharing needs the target's own depth).
void present(const render::RenderTarget& target, render::EglContext& context) {
  glBindFramebuffer(GL_READ_FRAMEBUFFER, target.framebuffer());
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  const auto w = static_cast<GLint>(target.width()), h = static_cast<GLint>(target.height());
  glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  (void)context.present();
}

void write_snapshot(const render::RenderTarget& target, long drawn, const std::string& out_dir) {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%06ld.png", drawn);
  if (auto s = io::write_png_rgb((std::filesystem::path(out_dir) / name).string(), target.width(), target.height(), target.read_rgb8()); !s)
    spdlog::warn("snapshot not written: {}", s.error().message);
}

void score(const sim::World& world, const SceneAssets& assets, const core::Pose& T_field_sensor_used, std::int64_t t_stamp, std::int64_t t_exposure,
           FrameRecord& record, RunResult& result) {
  const sim::UnitCalibration unit{assets.lens, assets.T_sensor_camera, assets.T_field_ct};
  double sum_px = 0, sum_mm = 0, sum_tracker = 0, sum_timing = 0, sum_calibration = 0, max_px = 0;
  int n = 0;
  for (const sim::WorldTarget& target : assets.targets) {
    const auto e = sim::overlay_error_parts(world, unit, T_field_sensor_used, t_stamp, t_exposure, target.ct_mm);
    if (!e) continue;
    ++n;
    sum_px += e->total_px, sum_mm += e->total_mm, max_px = std::max(max_px, e->total_px);
    sum_tracker += e->tracker_px, sum_timing += e->timing_px, sum_calibration += e->calibration_px;
    result.error_px.record(e->total_px);
    result.error_mm.record(e->total_mm);
  }
  if (n == 0) return;
  record.error_px = sum_px / n, record.error_mm = sum_mm / n, record.max_error_px = max_px;
  record.tracker_px = sum_tracker / n, record.timing_px = sum_timing / n, record.calibration_px = sum_calibration / n;
  result.tracker_px.record(record.tracker_px);
  result.timing_px.record(record.timing_px);
  result.calibration_px.record(record.calibration_px);
}

// The overlay's layers, only those listed, for the corrected image's pinhole, and the offscreen
// target they draw into. A scene without a lens calibration shows its video as it comes (an
// undistorted pinhole of the same size).
struct Overlay {
  render::SceneRenderer renderer;
  render::RenderTarget target;
};

core::Result<Overlay> make_overlay(const SceneConfig& scene, const SceneAssets& assets, std::uint32_t fourcc) {
  core::CameraModel lens = assets.lens;
  if (lens.width == 0) {
    lens.width = scene.width, lens.height = scene.height, lens.fx = lens.fy = scene.width;
    lens.cx = (scene.width - 1) / 2.0, lens.cy = (scene.height - 1) / 2.0;
  }
  const core::CameraModel corrected = core::pinhole_of(lens);
  render::SceneLayers layers;
  if (scene.video_layer) layers.video = render::SceneVideo{lens, fourcc, {}};
  if (scene.volume_layer) {
    render::SceneVolume v;
    v.volume = &*assets.ct;
    // Contrast-filled vessels (140..220 HU), the portal venous phase's.
    v.transfer.low = -200, v.transfer.high = 400;
    for (int hu = -200; hu <= 400; hu += 10) v.transfer.colour_sigma.emplace_back(0.9f, 0.3f, 0.3f, hu >= 140 && hu <= 220 ? 0.2f : 0.0f);
    // Half the mean voxel spacing between samples, as VTK's smart volume mapper steps
    // (bench_liver_scene: the error against a quarter of it, and the time).
    v.options.step_mm = assets.ct->geometry.spacing_mm.mean() / 2;
    v.ray_spacing_px = scene.volume_ray_spacing_px;
    v.options.clip = assets.volume_crop;
    layers.volume = v;
  }
  if (scene.label_layer)
    for (const NamedMesh& m : assets.meshes) layers.labels.push_back(m.mesh);
  if (scene.hud_layer) layers.hud = render::HudFont{};
  auto renderer = render::SceneRenderer::create(corrected, layers);
  if (!renderer) return renderer.error();
  auto target = render::RenderTarget::create(corrected.width, corrected.height);
  if (!target) return target.error();
  return Overlay{std::move(renderer.value()), std::move(target.value())};
}

// The surgeon's capture: the pose the frame is drawn with and, given --out, the frame as drawn
// (PNG written here, on the render thread: a press is rare, and the surgeon waits for it).
void capture_pose(const core::PoseAnswer& pose, const camera::Frame& frame, const render::RenderTarget& target, const RunOptions& options,
                  RunResult& result) {
  if (!pose.ok()) {
    spdlog::warn("capture_pose: no pose at this frame ({}); nothing captured", core::describe(pose.reason));
    return;
  }
  if (result.captured.size() == result.captured.capacity()) return;
  CapturedPose c{frame.t_capture_ns, frame.sequence, pose.pose.T_field_sensor, {}};
  if (!options.out_dir.empty()) {
    char name[32];
    std::snprintf(name, sizeof name, "capture_%03zu.png", result.captured.size() + 1);
    c.image = (std::filesystem::path(options.out_dir) / name).string();
    if (auto s = io::write_png_rgb(c.image, target.width(), target.height(), target.read_rgb8()); !s) {
      spdlog::warn("capture_pose: {}", s.error().message);
      c.image.clear();
    }
  }
  result.captured.push_back(std::move(c));
}

}  // namespace

core::Result<RunResult> run_scene(const SceneConfig& scene, SceneAssets& assets, render::EglContext& context, const RunOptions& options) {
  const hal::Clock& clock = hal::monotonic_clock();
  RunResult result;
  result.gl_description = context.description();
  if (assets.ct) result.volume_crop = assets.volume_crop, result.ct_size = assets.ct->geometry.size;
  std::optional<hal::ProcessRealtime> process_realtime;
  result.realtime = options.realtime;
  if (scene.lock_memory || scene.cpu_dma_latency) process_realtime.emplace(scene.lock_memory, scene.cpu_dma_latency, result.realtime);
  hal::setup_this_thread(as_configured(kRenderThread, scene), result.realtime);
  if (!scene.fifo) result.realtime.refused.push_back("SCHED_FIFO off in this scene (realtime.fifo: false)");

  FilterSettings filters;
  if (!scene.filter_config.empty())
    if (auto s = load_filter_config(scene.filter_config, filters); !s) return s.error();

  // Video first: the scene's lens must match what the device gives.
  ExposureLog exposures;
  auto video = open_video(scene, assets, exposures);
  if (!video) return video.error();
  const camera::CaptureRequest request{camera::fourcc_from_name(scene.video_format), scene.width, scene.height, scene.fps, 4};
  if (request.fourcc == 0) return refuse(scene.path + ": video.format '" + scene.video_format + "' is not a four-character code");
  camera::CaptureSupervisor capture(*video.value().capture, clock, request);
  auto negotiated = capture.connect();
  if (!negotiated) return core::Error{negotiated.error().kind, scene.video_device + ": " + negotiated.error().message};
  const camera::Negotiated mode = negotiated.value();
  if (mode.width != scene.width || mode.height != scene.height || mode.fourcc != request.fourcc)
    return refuse(scene.video_device + ": " + camera::describe_adjustment(request, mode) + "; the scene's lens is for " +
                  scene.video_format + " " + std::to_string(scene.width) + "x" + std::to_string(scene.height));
  result.video_fps = mode.fps;
  result.video_mode = camera::fourcc_name(mode.fourcc) + " " + std::to_string(mode.width) + "x" + std::to_string(mode.height) + " at " +
                      std::to_string(mode.fps).substr(0, 5) + " fps";

  auto overlay = make_overlay(scene, assets, mode.fourcc);
  if (!overlay) return overlay.error();
  render::SceneRenderer& renderer = overlay.value().renderer;
  render::RenderTarget& target = overlay.value().target;
  assets.ct.reset();  // in GPU memory now
  // The simulated path begins here, as the unit's loop does, not when the scene was read: a
  // volume layer's setup (seconds under ASan) would put one run further along it than another.
  if (assets.world) assets.world->begin_at(clock.now_ns());

  // The tracker, moved by the world when simulated.
  TrackerLinkOptions link_options{.port = scene.tracker_device, .config = scene.tracker_config};
  if (assets.world) {
    const sim::World* world = assets.world.get();
    link_options.motion = [world](int tool, std::int64_t t) {
      const core::Pose p = world->tool(tool, t);
      return sim::Pose{p.translation_mm, p.rotation};
    };
    link_options.jitter = scene.world->tracker_noise;
  }
  auto link = open_tracker_link(link_options);
  if (!link) return link.error();
  emtracker::LinkSupervisor supervisor(*link.value().tracker, clock);
  if (auto s = supervisor.connect(); !s) return core::Error{s.error().kind, scene.tracker_device + ": " + s.error().message};

  // Preallocated before the threads start.
  const bool calibrated = assets.lens.width != 0 && !scene.hand_eye.empty() && !scene.registration.empty();
  SharedTracking shared(filters.for_tool(scene.camera_sensor), filters.for_tool(scene.instrument));
  VideoFrame prototype;
  prototype.bytes.resize(mode.sizeimage);
  core::LatestSlot<VideoFrame> slot(prototype);
  std::counting_semaphore<> ready(0);
  if (options.snapshot_every > 0) std::filesystem::create_directories(options.out_dir);
  result.started_ns = clock.now_ns();
  std::unique_ptr<FrameLog> frame_log;
  if (!options.out_dir.empty()) {
    auto opened = FrameLog::open((std::filesystem::path(options.out_dir) / "frames.csv").string(), result.started_ns);
    if (!opened) return opened.error();
    frame_log = std::move(opened.value());
  }

  std::atomic<bool> stop{false};
  hal::RealtimeReport tracker_report, camera_report;
  StageHistograms tracker_stages;
  std::thread tracker_thread([&] {
    tracker_loop(supervisor, link.value().schedule, scene, filters, shared, tracker_stages, result.filter, tracker_report, stop);
  });
  std::thread camera_thread([&] { camera_loop(capture, slot, ready, scene, camera_report, stop); });

  ControlsShared controls_shared;
  OverlayControls controls(scene.volume_layer, scene.label_layer, scene.tools_layer);
  std::unique_ptr<ControlsThread> controls_thread;
  hal::RealtimeReport controls_report;
  if (scene.controls.foot_switch || scene.controls.gpio) {
    auto started = ControlsThread::start(scene, result.started_ns, controls_shared, controls_report);
    if (!started) {
      stop = true;
      camera_thread.join();
      tracker_thread.join();
      return started.error();
    }
    controls_thread = std::move(started.value());
  }
  result.captured.reserve(1024);
  hal::ServiceNotifier service;  // systemd's Type=notify and watchdog, when run as the unit's service
  service.notify("READY=1");
  StageHistograms& stages = result.stages;
  const std::int64_t nominal_period_ns = static_cast<std::int64_t>(1e9 / std::max(mode.fps, 1.0));
  const std::int64_t end_ns = options.duration_s ? result.started_ns + static_cast<std::int64_t>(*options.duration_s * 1e9) : INT64_MAX;
  std::optional<std::int64_t> previous_start;
  std::int64_t last_latency_receive = 0;
  double fps_estimate = NAN;
  long drawn = 0;
  render::HudState hud;
  while (!(options.stop_requested && options.stop_requested()) && clock.now_ns() < end_ns && (!options.frames || drawn < *options.frames)) {
    FrameRecord record;
    service.keep_alive(clock.now_ns());  // a loop that stops gets restarted
    const bool have_frame = ready.try_acquire_for(std::chrono::nanoseconds(scene.video_timeout_ns));
    while (ready.try_acquire()) {
    }
    const VideoFrame* frame = have_frame ? slot.take() : nullptr;
    if (have_frame && !frame) continue;  // a count for a frame already taken
    const std::int64_t t_start = clock.now_ns();
    if (previous_start) {
      stages.render_period.record(t_start - *previous_start);
      stages.jitter.record(std::abs(t_start - *previous_start - nominal_period_ns));
      const double fps_now = 1e9 / static_cast<double>(std::max<std::int64_t>(t_start - *previous_start, 1));
      fps_estimate = std::isnan(fps_estimate) ? fps_now : 0.9 * fps_estimate + 0.1 * fps_now;
    }
    previous_start = t_start;
    hud.frames_per_second = fps_estimate;
    controls.apply(controls_shared, result.actions);
    record.layers = controls.layers();
    renderer.show(record.layers & 1, record.layers & 2, record.layers & 4);
    target.bind();
    if (!frame) {
      record.reason = core::HideReason::no_video;
      hud.overlay_shown = false;
      hud.tracking.assign("no video");
      hud.hidden_because.assign("no video from ").append(scene.video_device);
      if (capture.reconnecting())
        hud.hidden_because.append(": reconnecting (")
            .append(capture.last_error() ? std::string_view(capture.last_error()->message) : std::string_view())
            .append(")");
      renderer.draw_no_video(hud);
    } else {
      camera::Frame f = frame->frame;
      f.data = {frame->bytes.data(), frame->size};
      stages.capture_to_render.record(t_start - f.t_capture_ns);
      record.video = true;
      record.t_capture_ns = f.t_capture_ns;
      record.sequence = f.sequence;
      if (renderer.has_video()) (void)renderer.upload(f);
      const TrackingAtFrame tracking = shared.at(f.t_capture_ns + scene.time_offset_ns, calibrated, !scene.instrument.empty());
      const core::OverlayGateInput& gate_input = tracking.gate;
      core::OverlayDecision decision = core::decide_overlay(gate_input, scene.gate);
      if (decision.shown() && !controls.overlay_on()) decision.reason = core::HideReason::switched_off;
      record.reason = decision.reason;
      record.pose_age_ms = decision.pose_age_ms;
      if (gate_input.pose.ok())
        for (int i = 0; i < 3; ++i) record.sensor_mm[i] = gate_input.pose.pose.T_field_sensor.translation_mm[i];
      std::optional<core::Pose> T_camera_ct;
      if (decision.shown())  // eq. 4.16
        T_camera_ct = assets.T_sensor_camera.inverse() * gate_input.pose.pose.T_field_sensor.inverse() * assets.T_field_ct;
      ToolState tool;
      if (scene.tools_layer && T_camera_ct) tool = instrument_drawing(tracking.instrument, assets);
      fill_hud(hud, decision, tool, scene);
      const std::span<const render::ToolDrawing> tools = tool.drawing ? std::span(&*tool.drawing, 1) : std::span<const render::ToolDrawing>{};
      renderer.draw(T_camera_ct, hud, tools);
      glFinish();
      if (controls.take_capture()) capture_pose(gate_input.pose, f, target, options, result);
      const std::int64_t t_composed = clock.now_ns();
      if (tracking.newest_receive_ns != last_latency_receive && tracking.newest_receive_ns != 0) {
        stages.latency.record(t_composed - tracking.newest_receive_ns);
        hud.latency_ms = static_cast<double>(t_composed - tracking.newest_receive_ns) / 1e6;
        last_latency_receive = tracking.newest_receive_ns;
      }
      if (assets.world && T_camera_ct)
        if (const auto exposed = exposures.find(f.sequence))
          score(*assets.world, assets, gate_input.pose.pose.T_field_sensor, f.t_capture_ns, *exposed, record, result);
    }
    glFinish();
    const std::int64_t t_composed = clock.now_ns();
    stages.render.record(t_composed - t_start);
    result.gl_errors += glGetError() != GL_NO_ERROR;
    if (options.window) present(target, context);
    stages.swap.record(clock.now_ns() - t_composed);
    controls_shared.light.store(static_cast<std::uint8_t>(core::status_light(record.reason)), std::memory_order_release);
    record.t_composed_ns = t_composed;
    ++drawn;
    if (options.snapshot_every > 0 && drawn % options.snapshot_every == 0) write_snapshot(target, drawn, options.out_dir);
    ++result.frames;
    ++result.frames_by_reason[static_cast<std::size_t>(record.reason)];
    if (frame_log) frame_log->push(record);
  }
  result.ended_ns = clock.now_ns();
  service.notify("STOPPING=1");
  if (frame_log) {
    result.frame_log_lost = frame_log->lost();
    if (auto s = frame_log->close(); !s) result.frame_log_error = s.error().message;
  }
  if (controls_thread) {
    controls_thread->stop();
    for (const LightChange& c : controls_thread->light_changes()) result.lights.emplace_back(c.t_ns, c.light);
    result.control_device_losses = controls_thread->device_losses();
  }
  stop = true;
  camera_thread.join();
  tracker_thread.join();
  supervisor.shutdown();
  stages.byte_to_sample = tracker_stages.byte_to_sample;
  stages.sample_to_filter = tracker_stages.sample_to_filter;
  stages.tracker_period = tracker_stages.tracker_period;
  stages.reply_period = tracker_stages.reply_period;
  for (auto* r : {&tracker_report, &camera_report, &controls_report}) {
    result.realtime.applied.insert(result.realtime.applied.end(), r->applied.begin(), r->applied.end());
    result.realtime.refused.insert(result.realtime.refused.end(), r->refused.begin(), r->refused.end());
  }
  result.link = supervisor.counters();
  result.capture = capture.counters();
  result.slot_overwritten = slot.overwritten();
  if (video.value().painter_error && !video.value().painter_error->empty()) return refuse(*video.value().painter_error);
  return result;
}

}  // namespace lapnav::app
