#include "run_loop.hpp"

#include <GLES3/gl3.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <filesystem>
#include <mutex>
#include <semaphore>
#include <thread>

#include "lapnav/camera/capture_supervisor.hpp"
#include "lapnav/camera/v4l2_capture.hpp"
#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/core/pipeline/latest_slot.hpp"
#include "lapnav/core/time/pose_history.hpp"
#include "lapnav/core/volume/nearest_surface.hpp"
#include "lapnav/emtracker/link_supervisor.hpp"
#include "lapnav/hal/systemd_notify.hpp"
#include "lapnav/io/png.hpp"
#include "lapnav/render/render_target.hpp"
#include "lapnav/render/scene.hpp"
#include "lapnav/sim/scene_camera.hpp"
#include "filter_config.hpp"
#include "run_controls.hpp"
#include "tracker_link.hpp"
#include "video_source.hpp"

namespace lapnav::app {
namespace {

// The unit's threads (DESIGN.md: declared in one table). The tracker outranks the camera, which
// outranks the renderer: a late pose costs every later frame, a late frame only itself.
constexpr hal::ThreadSpec kTrackerThread{"lapnav-tracker", 80, -1};
constexpr hal::ThreadSpec kCameraThread{"lapnav-camera", 70, -1};
constexpr hal::ThreadSpec kRenderThread{"lapnav-render", 60, -1};

hal::ThreadSpec as_configured(hal::ThreadSpec spec, const SceneConfig& scene) {
  if (!scene.fifo) spec.fifo_priority = 0;
  return spec;
}

// The simulated laparoscope's liver: on llvmpipe, 60k triangles took 29 ms a frame, 6k 13 ms,
// and the camera shares the two cores with the unit; the shading hides the facets.
constexpr std::size_t kSceneCameraTriangles = 6000;

core::Error refuse(const std::string& why) { return core::Error{core::ErrorKind::invalid_argument, why}; }

// One tool's tracking state, shared by the tracker thread (writes) and the render thread (reads).
struct TrackedTool {
  explicit TrackedTool(std::int64_t horizon_ns) : history(256, horizon_ns) {}  // 6 s at 40 Hz
  core::PoseHistory history;
  std::optional<std::int64_t> newest_t_ns;
  std::optional<double> newest_rms_mm;
  std::int64_t newest_receive_ns = 0;
};

struct SharedTracking {
  SharedTracking(std::int64_t camera_horizon_ns, std::int64_t instrument_horizon_ns) : camera(camera_horizon_ns), instrument(instrument_horizon_ns) {}
  std::mutex mutex;
  TrackedTool camera, instrument;
  bool link_up = false;
};

// A copy of a captured frame, owned by the latest-frame slot.
struct VideoFrame {
  std::vector<std::uint8_t> bytes;
  std::size_t size = 0;
  camera::Frame frame;  // its data points into `bytes` once taken
};

// When each simulated frame was truly exposed, by sequence: written by the scene camera's
// painter on the capture thread, read by the render thread to score the frame.
class ExposureLog {
 public:
  void record(std::uint32_t sequence, std::int64_t t_ns) {
    std::lock_guard lock(mutex_);
    entries_[next_++ % entries_.size()] = {sequence, t_ns, true};
  }
  std::optional<std::int64_t> find(std::uint32_t sequence) const {
    std::lock_guard lock(mutex_);
    for (std::size_t k = 1; k <= entries_.size(); ++k) {  // newest first: a restarted stream reuses numbers
      const Entry& e = entries_[(next_ - k) % entries_.size()];
      if (e.used && e.sequence == sequence) return e.t_ns;
    }
    return std::nullopt;
  }

 private:
  struct Entry {
    std::uint32_t sequence = 0;
    std::int64_t t_ns = 0;
    bool used = false;
  };
  mutable std::mutex mutex_;
  std::array<Entry, 64> entries_{};
  std::size_t next_ = 0;
};

struct VideoInput {
  std::unique_ptr<hal::VideoDevice> device;
  std::unique_ptr<camera::FrameSource> capture;
  std::shared_ptr<std::string> painter_error;  // the scene camera's, when simulated
};

core::Result<VideoInput> open_video(const SceneConfig& scene, const SceneAssets& assets, ExposureLog& exposures) {
  VideoInput in;
  if (scene.video_device == "sim:scene") {
    const sim::World& world = *assets.world;
    sim::SceneCameraFeed feed = sim::scene_camera_feed(world.phantom(), world.config().lens,
                                                       [&world](std::int64_t t) { return world.T_camera_ct(t); },
                                                       {.triangle_budget = kSceneCameraTriangles});
    in.painter_error = feed.error;
    sim::FramePainter painter = [paint = std::move(feed.painter), &exposures](std::span<std::uint8_t> image, const v4l2_pix_format& fmt,
                                                                              std::uint32_t sequence, std::int64_t t_ns) {
      exposures.record(sequence, t_ns);
      return paint(image, fmt, sequence, t_ns);
    };
    in.device = std::make_unique<sim::SimCaptureCard>(hal::monotonic_clock(), scene.world->video, std::move(painter));
    in.capture = std::make_unique<camera::V4l2Capture>(*in.device, hal::monotonic_clock(), scene.video_device);
    return in;
  }
  auto source = make_video_source(scene.video_device);
  if (!source) return source.error();
  in.device = std::move(source.value().device);
  in.capture = std::move(source.value().capture);
  return in;
}

void tracker_loop(emtracker::LinkSupervisor& link, std::int64_t period_ns, const SceneConfig& scene, const FilterSettings& filters,
                  SharedTracking& shared, StageHistograms& stages, core::PoseFilterCounters& filter_counters, hal::RealtimeReport& report,
                  const std::atomic<bool>& stop) {
  hal::setup_this_thread(as_configured(kTrackerThread, scene), report);
  const hal::Clock& clock = hal::monotonic_clock();
  core::PoseFilter camera_filter(filters.for_tool(scene.camera_sensor)), instrument_filter(filters.for_tool(scene.instrument));
  std::array<core::ToolSample, emtracker::kMaxToolsPerFrame> buf;
  std::optional<std::int64_t> previous_sample_ns;
  std::int64_t next = clock.now_ns();
  while (!stop.load(std::memory_order_relaxed)) {
    const std::size_t n = link.poll(buf);
    const std::int64_t decoded = clock.now_ns();
    const bool up = link.state() == emtracker::LinkSupervisor::State::tracking;
    for (std::size_t i = 0; i < n; ++i) {
      const core::ToolSample& s = buf[i];
      const bool is_camera = s.tool_name() == scene.camera_sensor;
      if (!is_camera && (scene.instrument.empty() || s.tool_name() != scene.instrument)) continue;
      core::PoseFilter& filter = is_camera ? camera_filter : instrument_filter;
      stages.byte_to_sample.record(decoded - s.t_receive_ns);
      const core::UpdateOutcome outcome = filter.update(s);
      const bool has_state = outcome == core::UpdateOutcome::accepted || outcome == core::UpdateOutcome::initialised ||
                             outcome == core::UpdateOutcome::rejected_gate;
      const core::FilteredPose state = has_state ? filter.state() : core::FilteredPose{};
      {
        std::lock_guard lock(shared.mutex);
        TrackedTool& tool = is_camera ? shared.camera : shared.instrument;
        const bool pushed = has_state ? tool.history.push(state)
                                      : outcome == core::UpdateOutcome::no_pose &&
                                            tool.history.push_missing(s.t_sample_ns, s.status == core::ToolStatus::out_of_volume ? core::kPoseOutOfVolume : 0);
        if (pushed) {
          tool.newest_t_ns = s.t_sample_ns;
          tool.newest_rms_mm = s.quality;
          tool.newest_receive_ns = s.t_receive_ns;
        }
        shared.link_up = up;
      }
      stages.sample_to_filter.record(clock.now_ns() - decoded);
      if (is_camera) {
        if (previous_sample_ns) stages.tracker_period.record(s.t_sample_ns - *previous_sample_ns);
        previous_sample_ns = s.t_sample_ns;
      }
    }
    if (n == 0) {
      std::lock_guard lock(shared.mutex);
      shared.link_up = up;
    }
    next = std::max(next + period_ns, clock.now_ns());  // no burst to catch up after a reconnect
    clock.sleep_until_ns(next);
  }
  filter_counters = camera_filter.counters();
}

void camera_loop(camera::CaptureSupervisor& capture, core::LatestSlot<VideoFrame>& slot, std::counting_semaphore<>& ready,
                 const SceneConfig& scene, hal::RealtimeReport& report, const std::atomic<bool>& stop) {
  hal::setup_this_thread(as_configured(kCameraThread, scene), report);
  while (!stop.load(std::memory_order_relaxed)) {
    const auto f = capture.next(50);
    if (!f) continue;
    VideoFrame& back = slot.back();
    if (f->data.size() <= back.bytes.size()) {
      std::copy(f->data.begin(), f->data.end(), back.bytes.begin());
      back.size = f->data.size();
      back.frame = *f;
      slot.publish();
      ready.release();
    }
    (void)capture.release(*f);
  }
}

// The overlay's tools: the instrument's tip and shaft in CT space, and the nearest shown
// structure's closest point.
struct ToolState {
  std::optional<render::ToolDrawing> drawing;
  std::string nearest;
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

std::string hidden_sentence(const core::OverlayDecision& d, const core::OverlayGateConfig& gate) {
  std::string s(core::describe(d.reason));
  if (d.reason == core::HideReason::pose_stale && std::isfinite(d.pose_age_ms))
    s.append(" (").append(std::to_string(static_cast<long>(d.pose_age_ms))).append(" ms, limit ")
        .append(std::to_string(gate.max_pose_age_ns / 1'000'000)).append(" ms)");
  return s;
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
    if (result.target_errors_px.size() < result.target_errors_px.capacity()) {
      result.target_errors_px.push_back(e->total_px);
      result.target_errors_mm.push_back(e->total_mm);
    }
  }
  if (n == 0) return;
  record.error_px = sum_px / n, record.error_mm = sum_mm / n, record.max_error_px = max_px;
  record.tracker_px = sum_tracker / n, record.timing_px = sum_timing / n, record.calibration_px = sum_calibration / n;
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
  std::optional<hal::ProcessRealtime> process_realtime;
  if (scene.lock_memory || scene.cpu_dma_latency) process_realtime.emplace(result.realtime);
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

  // The overlay's layers, only those listed, for the corrected image's pinhole. A scene without
  // a lens calibration shows its video as it comes (an undistorted pinhole of the same size).
  core::CameraModel lens = assets.lens;
  if (lens.width == 0) {
    lens.width = scene.width, lens.height = scene.height, lens.fx = lens.fy = scene.width;
    lens.cx = (scene.width - 1) / 2.0, lens.cy = (scene.height - 1) / 2.0;
  }
  const core::CameraModel corrected = core::pinhole_of(lens);
  render::SceneLayers layers;
  if (scene.video_layer) layers.video = render::SceneVideo{lens, mode.fourcc, {}};
  if (scene.volume_layer) {
    render::SceneVolume v;
    v.volume = &*assets.ct;
    // Contrast-filled vessels (140..220 HU), the portal venous phase's.
    v.transfer.low = -200, v.transfer.high = 400;
    for (int hu = -200; hu <= 400; hu += 10) v.transfer.colour_sigma.emplace_back(0.9f, 0.3f, 0.3f, hu >= 140 && hu <= 220 ? 0.2f : 0.0f);
    layers.volume = v;
  }
  if (scene.label_layer)
    for (const NamedMesh& m : assets.meshes) layers.labels.push_back(m.mesh);
  if (scene.hud_layer) layers.hud = render::HudFont{};
  auto renderer = render::SceneRenderer::create(corrected, layers);
  if (!renderer) return renderer.error();
  auto target = render::RenderTarget::create(corrected.width, corrected.height);
  if (!target) return target.error();
  assets.ct.reset();  // in GPU memory now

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
  SharedTracking shared(filters.for_tool(scene.camera_sensor).horizon_ns, filters.for_tool(scene.instrument).horizon_ns);
  VideoFrame prototype;
  prototype.bytes.resize(mode.sizeimage);
  core::LatestSlot<VideoFrame> slot(prototype);
  std::counting_semaphore<> ready(0);
  const double expected_frames = options.frames ? static_cast<double>(*options.frames)
                                 : options.duration_s ? *options.duration_s * std::max(mode.fps, 1.0) * 1.5 + 100
                                                      : 15 * 60 * 60.0;
  result.frames.reserve(static_cast<std::size_t>(std::min(expected_frames, 2e6)));
  if (assets.world) {
    result.target_errors_px.reserve(result.frames.capacity() * assets.targets.size());
    result.target_errors_mm.reserve(result.frames.capacity() * assets.targets.size());
  }
  if (options.snapshot_every > 0) std::filesystem::create_directories(options.out_dir);

  std::atomic<bool> stop{false};
  hal::RealtimeReport tracker_report, camera_report;
  StageHistograms tracker_stages;
  std::thread tracker_thread([&] {
    tracker_loop(supervisor, link.value().poll_period_ns, scene, filters, shared, tracker_stages, result.filter, tracker_report, stop);
  });
  std::thread camera_thread([&] { camera_loop(capture, slot, ready, scene, camera_report, stop); });

  result.started_ns = clock.now_ns();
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
    renderer.value().show(record.layers & 1, record.layers & 2, record.layers & 4);
    target.value().bind();
    if (!frame) {
      record.reason = core::HideReason::no_video;
      hud.overlay_shown = false;
      hud.tracking = "no video";
      hud.hidden_because = "no video from " + scene.video_device +
                           (capture.reconnecting() ? ": reconnecting (" + capture.last_error().value_or(core::Error{}).message + ")" : "");
      renderer.value().draw_no_video(hud);
    } else {
      camera::Frame f = frame->frame;
      f.data = {frame->bytes.data(), frame->size};
      stages.capture_to_render.record(t_start - f.t_capture_ns);
      record.video = true;
      record.t_capture_ns = f.t_capture_ns;
      record.sequence = f.sequence;
      if (renderer.value().has_video()) (void)renderer.value().upload(f);
      const std::int64_t t_pose = f.t_capture_ns + scene.time_offset_ns;
      core::OverlayGateInput gate_input;
      core::PoseAnswer instrument;
      std::int64_t newest_receive = 0;
      {
        std::lock_guard lock(shared.mutex);
        gate_input.pose = shared.camera.history.at(t_pose);
        gate_input.newest_measurement_ns = shared.camera.newest_t_ns;
        gate_input.newest_rms_mm = shared.camera.newest_rms_mm;
        gate_input.link_up = shared.link_up;
        newest_receive = shared.camera.newest_receive_ns;
        if (!scene.instrument.empty()) instrument = shared.instrument.history.at(t_pose);
      }
      gate_input.calibrated = calibrated;
      gate_input.t_frame_ns = t_pose;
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
      if (scene.tools_layer && T_camera_ct) tool = instrument_drawing(instrument, assets);
      hud.overlay_shown = decision.shown();
      hud.tracking = decision.shown() ? "tracking" : std::string(core::describe(decision.reason)).substr(0, 24);
      hud.hidden_because = decision.shown() ? "" : hidden_sentence(decision, scene.gate);
      hud.pose_age_ms = decision.pose_age_ms;
      hud.tip_nearest = scene.tools_layer ? (tool.nearest.empty() ? "no instrument" : tool.nearest) : "";
      hud.tip_distance_mm = tool.distance_mm;
      const std::span<const render::ToolDrawing> tools = tool.drawing ? std::span(&*tool.drawing, 1) : std::span<const render::ToolDrawing>{};
      renderer.value().draw(T_camera_ct, hud, tools);
      glFinish();
      if (controls.take_capture()) capture_pose(gate_input.pose, f, target.value(), options, result);
      const std::int64_t t_composed = clock.now_ns();
      if (newest_receive != last_latency_receive && newest_receive != 0) {
        stages.latency.record(t_composed - newest_receive);
        hud.latency_ms = static_cast<double>(t_composed - newest_receive) / 1e6;
        last_latency_receive = newest_receive;
      }
      if (assets.world && T_camera_ct)
        if (const auto exposed = exposures.find(f.sequence))
          score(*assets.world, assets, gate_input.pose.pose.T_field_sensor, f.t_capture_ns, *exposed, record, result);
    }
    glFinish();
    const std::int64_t t_composed = clock.now_ns();
    stages.render.record(t_composed - t_start);
    result.gl_errors += glGetError() != GL_NO_ERROR;
    if (options.window) {
      glBindFramebuffer(GL_READ_FRAMEBUFFER, target.value().framebuffer());
      glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
      glBlitFramebuffer(0, 0, static_cast<GLint>(corrected.width), static_cast<GLint>(corrected.height), 0, 0,
                        static_cast<GLint>(corrected.width), static_cast<GLint>(corrected.height), GL_COLOR_BUFFER_BIT, GL_NEAREST);
      (void)context.present();
    }
    stages.swap.record(clock.now_ns() - t_composed);
    controls_shared.light.store(static_cast<std::uint8_t>(core::status_light(record.reason)), std::memory_order_release);
    record.t_composed_ns = t_composed;
    ++drawn;
    if (options.snapshot_every > 0 && drawn % options.snapshot_every == 0) {
      const std::vector<std::uint8_t> rgb = target.value().read_rgb8();
      char name[32];
      std::snprintf(name, sizeof name, "frame_%06ld.png", drawn);
      if (auto s = io::write_png_rgb((std::filesystem::path(options.out_dir) / name).string(), corrected.width, corrected.height, rgb); !s)
        spdlog::warn("snapshot not written: {}", s.error().message);
    }
    if (result.frames.size() < result.frames.capacity()) result.frames.push_back(record);
    else ++result.frames_not_recorded;
  }
  result.ended_ns = clock.now_ns();
  service.notify("STOPPING=1");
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
