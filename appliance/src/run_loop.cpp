#include "lapnav/appliance/run_loop.hpp"

#include <spdlog/spdlog.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <semaphore>
#include <span>
#include <string_view>
#include <thread>

#include "lapnav/appliance/frame_log.hpp"
#include "lapnav/appliance/overlay_layers.hpp"
#include "lapnav/appliance/run_controls.hpp"
#include "lapnav/appliance/run_devices.hpp"
#include "lapnav/appliance/run_igtl.hpp"
#include "lapnav/appliance/run_recording.hpp"
#include "lapnav/appliance/session_replay.hpp"
#include "lapnav/appliance/tracker_link.hpp"
#include "lapnav/appliance/truth_scoring.hpp"
#include "lapnav/camera/capture_supervisor.hpp"
#include "lapnav/core/pipeline/frame_rate.hpp"
#include "lapnav/core/pipeline/latest_slot.hpp"
#include "lapnav/core/pipeline/noise_warning.hpp"
#include "lapnav/core/registration/overlay_chain.hpp"
#include "lapnav/hal/systemd_notify.hpp"
#include "lapnav/io/png.hpp"

namespace lapnav::appliance {
namespace {

void write_snapshot(const render::RenderTarget& target, long drawn, const std::string& out_dir) {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%06ld.png", drawn);
  if (auto s = io::write_png_rgb((std::filesystem::path(out_dir) / name).string(), target.width(), target.height(),
                                 target.read_rgb8());
      !s)
    spdlog::warn("snapshot not written: {}", s.error().message);
}

// The surgeon's capture: the pose the frame is drawn with and, given --out, the frame as drawn
// (PNG written here, on the render thread: a press is rare, and the surgeon waits for it).
void capture_pose(const core::PoseAnswer& pose, const camera::Frame& frame, const render::RenderTarget& target,
                  const RunOptions& options, RunResult& result) {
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

// The scene's tracker driven by a replay's line at `path`: the driver and settings the scene
// names for its device.
core::Status replayed_tracker(TrackerLinkOptions& o, const std::string& path) {
  auto uri = parse_device_uri(o.port);
  if (!uri) return uri.error();
  o.tracker = uri.value().sim_protocol;  // empty for a real device: the Aurora
  o.baud = uri.value().baud;
  if (uri.value().tools > 0 && o.tracker == "minibird") o.birds = uri.value().tools;
  o.port = path;
  return {};
}

}  // namespace

// Everything the loop holds from start() to finish(). The threads refer to its members, so it
// stays where it was made, and its threads stop before anything they use goes.
struct RunLoop::State {
  State(const SceneConfig& scene_, SceneAssets& assets_, render::EglContext& context_, const RunOptions& options_)
      : scene(scene_), assets(assets_), context(context_), options(options_) {}
  ~State() { stop_threads(); }

  void stop_threads() {
    on_clock.reset();  // the joins below are waits the clock cannot see
    if (controls_thread) controls_thread->stop();
    stop = true;
    if (camera_thread.joinable()) camera_thread.join();
    if (tracker_thread.joinable()) tracker_thread.join();
  }

  const SceneConfig& scene;
  SceneAssets& assets;
  render::EglContext& context;
  const RunOptions& options;
  const hal::Clock& clock = *options.clock;
  std::optional<hal::ClockThread> on_clock;  // this (the render) thread's part in a stepped clock
  RunResult result;
  std::optional<hal::ProcessRealtime> process_realtime;
  FilterSettings filters;

  ExposureLog exposures;
  VideoInput video;
  std::optional<camera::CaptureSupervisor> capture;
  camera::Negotiated mode;
  std::optional<Overlay> overlay;
  TrackerLink link;
  std::optional<emtracker::LinkSupervisor> supervisor;
  bool calibrated = false;
  std::optional<SharedTracking> shared;
  std::optional<core::LatestSlot<VideoFrame>> slot;
  std::counting_semaphore<> ready{0};
  std::uint64_t superseded = 0;  // the camera thread's, read once it stopped
  std::unique_ptr<FrameLog> frame_log;
  std::unique_ptr<RunRecording> recording;
  bool told_record_stop = false;
  std::unique_ptr<IgtlFeed> igtl;  // the OpenIGTLink server, or null

  std::atomic<bool> stop{false};
  hal::RealtimeReport tracker_report, camera_report, controls_report;
  StageHistograms tracker_stages;
  std::thread tracker_thread, camera_thread;
  ControlsShared controls_shared;
  std::optional<OverlayControls> controls;
  std::unique_ptr<ControlsThread> controls_thread;
  hal::ServiceNotifier service;  // systemd's Type=notify and watchdog, when run as the unit's service

  std::int64_t nominal_period_ns = 0, end_ns = INT64_MAX;
  std::optional<std::int64_t> previous_start;
  std::int64_t last_latency_receive = 0;
  core::FrameRate frame_rate;
  long drawn = 0;
  render::HudState hud;
  core::NoiseWarning camera_noise_warning{"camera sensor"}, instrument_noise_warning{"instrument"};
  std::string instrument_warning;

  core::Status open_devices();
  core::Status start_threads();
  void show_frame(const VideoFrame* frame, std::int64_t t_start, FrameRecord& record);
  void show_no_video(FrameRecord& record);
  void warn_of_noise(const TrackingAtFrame& tracking, FrameRecord& record);
};

void RunLoop::State::warn_of_noise(const TrackingAtFrame& tracking, FrameRecord& record) {
  const core::FilterNoise& camera = tracking.camera_noise;
  constexpr double kDeg = 180 / std::numbers::pi;
  record.sensor_noise_mm = camera.learned.position_sigma_mm.value_or(NAN);
  record.sensor_noise_deg = camera.learned.rotation_sigma_rad ? *camera.learned.rotation_sigma_rad * kDeg : NAN;
  record.noise_warning = camera_noise_warning.update(camera, hud.warning);
  if (!scene.instrument.empty() && instrument_noise_warning.update(tracking.instrument_noise, instrument_warning)) {
    hud.warning.append(hud.warning.empty() ? "" : "; ").append(instrument_warning);
    record.noise_warning = true;
  }
  result.noise_warning_frames += record.noise_warning;
}

core::Status RunLoop::State::open_devices() {
  if (!scene.filter_config.empty())
    if (auto s = load_filter_config(scene.filter_config, filters); !s) return s.error();

  // Video first: the scene's lens must match what the device gives.
  if (options.replay) {
    VideoSource replayed = options.replay->open_video(clock);
    video.device = std::move(replayed.device);
    video.capture = std::move(replayed.capture);
  } else {
    auto opened_video = open_video(scene, assets, exposures, clock);
    if (!opened_video) return opened_video.error();
    video = std::move(opened_video.value());
  }
  const camera::CaptureRequest request{camera::fourcc_from_name(scene.video_format), scene.width, scene.height,
                                       scene.fps, 4};
  if (request.fourcc == 0)
    return core::invalid(scene.path + ": video.format '" + scene.video_format + "' is not a four-character code");
  capture.emplace(*video.capture, clock, request);
  auto negotiated = capture->connect();
  if (!negotiated) return core::Error{negotiated.error().kind, scene.video_device + ": " + negotiated.error().message};
  mode = negotiated.value();
  if (mode.width != scene.width || mode.height != scene.height || mode.fourcc != request.fourcc)
    return core::invalid(scene.video_device + ": " + camera::describe_adjustment(request, mode) +
                         "; the scene's lens is for " + scene.video_format + " " + std::to_string(scene.width) + "x" +
                         std::to_string(scene.height));
  if (recording) recording->open_video(mode);
  if (igtl) igtl->expect_video(mode);
  result.video_fps = mode.fps;
  result.video_mode = camera::fourcc_name(mode.fourcc) + " " + std::to_string(mode.width) + "x" +
                      std::to_string(mode.height) + " at " + std::to_string(mode.fps).substr(0, 5) + " fps";

  auto made = make_overlay(scene, assets, mode.fourcc);
  if (!made) return made.error();
  overlay.emplace(std::move(made.value()));
  assets.ct.reset();  // in GPU memory now
  // The simulated path begins here, as the unit's loop does, not when the scene was read: a
  // volume layer's setup (seconds under ASan) would put one run further along it than another.
  if (assets.world) assets.world->begin_at(clock.now_ns());

  // The tracker, moved by the world when simulated.
  TrackerLinkOptions link_options{.port = scene.tracker_device,
                                  .config = scene.tracker_config,
                                  .clock = &clock,
                                  .recorder = recording ? &recording->recorder() : nullptr};
  if (options.replay) {
    auto path = options.replay->start_tracker(clock);
    if (!path) return path.error();
    if (auto s = replayed_tracker(link_options, path.value()); !s) return s.error();
  } else if (assets.world) {
    const sim::World* world = assets.world.get();
    link_options.motion = [world](int tool, std::int64_t t) {
      const core::Pose p = world->tool(tool, t);
      return sim::Pose{p.translation_mm, p.rotation};
    };
    link_options.jitter = scene.world->tracker_noise;
  }
  auto opened_link = open_tracker_link(link_options);
  if (!opened_link) return opened_link.error();
  link = std::move(opened_link.value());
  supervisor.emplace(*link.tracker, clock);
  if (auto s = supervisor->connect(); !s) {
    if (!options.replay) return core::Error{s.error().kind, scene.tracker_device + ": " + s.error().message};
    const std::string why = options.replay->tracker_diverged(INT64_MAX);
    return core::Error{s.error().kind,
                       "the replayed tracker: " + s.error().message + (why.empty() ? std::string() : "; " + why)};
  }
  return {};
}

core::Status RunLoop::State::start_threads() {
  // Preallocated before the threads start.
  calibrated = assets.lens.width != 0 && !scene.hand_eye.empty() && !scene.registration.empty();
  shared.emplace(filters.for_tool(scene.camera_sensor), filters.for_tool(scene.instrument));
  shared->link_up = supervisor->state() == emtracker::LinkSupervisor::State::tracking;  // connected, no sample yet
  VideoFrame prototype;
  prototype.bytes.resize(mode.sizeimage);
  slot.emplace(prototype);
  if (options.snapshot_every > 0) std::filesystem::create_directories(options.out_dir);
  result.started_ns = clock.now_ns();
  if (!options.out_dir.empty()) {
    auto opened = FrameLog::open((std::filesystem::path(options.out_dir) / "frames.csv").string(), result.started_ns);
    if (!opened) return opened.error();
    frame_log = std::move(opened.value());
  }
  tracker_thread = hal::thread_on_clock(clock, [this] {
    tracker_loop(*supervisor, link.schedule, scene, filters, *shared, tracker_stages, result.filter, tracker_report,
                 stop, clock, {recording.get(), igtl.get()});
  });
  camera_thread = hal::thread_on_clock(clock, [this] {
    camera_loop(*capture, *slot, ready, superseded, scene, camera_report, stop, clock, {recording.get(), igtl.get()});
  });
  controls.emplace(scene.volume_layer, scene.label_layer, scene.tools_layer);
  if ((scene.controls.foot_switch || scene.controls.gpio) && !options.replay) {
    auto started = ControlsThread::start(scene, result.started_ns, controls_shared, controls_report, clock);
    if (!started) return started.error();
    controls_thread = std::move(started.value());
  }
  result.captured.reserve(1024);
  service.notify("READY=1");
  nominal_period_ns = static_cast<std::int64_t>(1e9 / std::max(mode.fps, 1.0));
  if (options.duration_s) end_ns = result.started_ns + static_cast<std::int64_t>(*options.duration_s * 1e9);
  return {};
}

core::Result<std::unique_ptr<RunLoop>> RunLoop::start(const SceneConfig& scene, SceneAssets& assets,
                                                      render::EglContext& context, const RunOptions& options) {
  auto s = std::make_unique<State>(scene, assets, context, options);
  s->on_clock.emplace(s->clock);
  s->result.gl_description = context.description();
  if (assets.ct) s->result.volume_crop = assets.volume_crop, s->result.ct_size = assets.ct->geometry.size;
  s->result.realtime = options.realtime;
  if (scene.lock_memory || scene.cpu_dma_latency)
    s->process_realtime.emplace(scene.lock_memory, scene.cpu_dma_latency, s->result.realtime);
  hal::setup_this_thread(as_configured(kRenderThread, scene), s->result.realtime);
  if (!scene.fifo) s->result.realtime.refused.push_back("SCHED_FIFO off in this scene (realtime.fifo: false)");
  if (!options.record_dir.empty()) {
    auto r = RunRecording::start(options.record_dir, scene, assets, options.command, s->clock.now_ns());
    if (!r) return r.error();
    s->recording = std::move(r.value());
  }
  if (scene.openigtlink || options.igtl_port) {
    auto served = IgtlFeed::start(scene, assets, options.igtl_port, s->clock);
    if (!served) return served.error();
    s->igtl = std::move(served.value());
    s->result.igtl_port = s->igtl->server().port();
  }
  if (auto st = s->open_devices(); !st) return st.error();
  if (auto st = s->start_threads(); !st) return st.error();
  return std::unique_ptr<RunLoop>(new RunLoop(std::move(s)));
}

RunLoop::RunLoop(std::unique_ptr<State> state) : s_(std::move(state)) {}
RunLoop::~RunLoop() = default;

void RunLoop::State::show_no_video(FrameRecord& record) {
  record.reason = core::HideReason::no_video;
  hud.overlay_shown = false;
  hud.warning.clear();
  hud.tracking.assign("no video");
  hud.hidden_because.assign("no video from ").append(scene.video_device);
  if (capture->reconnecting())
    hud.hidden_because.append(": reconnecting (")
        .append(capture->last_error() ? std::string_view(capture->last_error()->message) : std::string_view())
        .append(")");
  overlay->renderer.draw_no_video(hud);
}

void RunLoop::State::show_frame(const VideoFrame* frame, std::int64_t t_start, FrameRecord& record) {
  StageHistograms& stages = result.stages;
  camera::Frame f = frame->frame;
  f.data = {frame->bytes.data(), frame->size};
  stages.capture_to_render.record(t_start - f.t_capture_ns);
  record.video = true;
  record.t_capture_ns = f.t_capture_ns;
  record.sequence = f.sequence;
  render::SceneRenderer& renderer = overlay->renderer;
  if (renderer.has_video()) (void)renderer.upload(f);
  const TrackingAtFrame tracking =
      shared->at(f.t_capture_ns + scene.time_offset_ns, calibrated, !scene.instrument.empty());
  const core::OverlayGateInput& gate_input = tracking.gate;
  core::OverlayDecision decision = core::decide_overlay(gate_input, scene.gate);
  if (decision.shown() && !controls->overlay_on()) decision.reason = core::HideReason::switched_off;
  record.reason = decision.reason;
  record.pose_age_ms = decision.pose_age_ms;
  if (gate_input.pose.ok())
    for (int i = 0; i < 3; ++i) record.sensor_mm[i] = gate_input.pose.pose.T_field_sensor.translation_mm[i];
  std::optional<core::Pose> T_camera_ct;
  if (decision.shown())
    T_camera_ct = core::camera_from_ct(gate_input.pose.pose.T_field_sensor, assets.T_sensor_camera, assets.T_field_ct);
  InstrumentDrawing tool;
  if (scene.tools_layer && T_camera_ct) tool = instrument_drawing(tracking.instrument, assets);
  fill_hud(hud, decision, tool, scene);
  warn_of_noise(tracking, record);
  const std::span<const render::ToolDrawing> tools =
      tool.drawing ? std::span(&*tool.drawing, 1) : std::span<const render::ToolDrawing>{};
  renderer.draw(T_camera_ct, hud, tools);
  context.finish();
  if (controls->take_capture()) capture_pose(gate_input.pose, f, overlay->target, options, result);
  const std::int64_t t_composed = clock.now_ns();
  if (tracking.newest_receive_ns != last_latency_receive && tracking.newest_receive_ns != 0) {
    stages.latency.record(t_composed - tracking.newest_receive_ns);
    hud.latency_ms = static_cast<double>(t_composed - tracking.newest_receive_ns) / 1e6;
    last_latency_receive = tracking.newest_receive_ns;
  }
  if (assets.world && T_camera_ct)
    if (const auto exposed = exposures.find(f.sequence))
      score_frame(*assets.world, assets, gate_input.pose.pose.T_field_sensor, f.t_capture_ns, *exposed, record, result);
}

bool RunLoop::step() {
  State& s = *s_;
  StageHistograms& stages = s.result.stages;
  while (true) {
    if ((s.options.stop_requested && s.options.stop_requested()) || s.clock.now_ns() >= s.end_ns ||
        (s.options.frames && s.drawn >= *s.options.frames))
      return false;
    s.service.keep_alive(s.clock.now_ns());  // a loop that stops gets restarted
    const bool have_frame = hal::wait_until(
        s.clock, s.clock.now_ns() + s.scene.video_timeout_ns, [&] { return s.slot->fresh(); },
        [&](std::int64_t left_ns) { return s.ready.try_acquire_for(std::chrono::nanoseconds(left_ns)); });
    while (s.ready.try_acquire()) {
    }
    const VideoFrame* frame = have_frame ? s.slot->take() : nullptr;
    if (have_frame && !frame) continue;  // a count for a frame already taken
    FrameRecord record;
    const std::int64_t t_start = s.clock.now_ns();
    if (s.previous_start) {
      stages.render_period.record(t_start - *s.previous_start);
      stages.jitter.record(std::abs(t_start - *s.previous_start - s.nominal_period_ns));
      s.frame_rate.record(t_start - *s.previous_start);
    }
    s.previous_start = t_start;
    s.hud.frames_per_second = s.frame_rate.per_second();
    if (s.options.replay) s.options.replay->press_controls(s.controls_shared, t_start);
    s.controls->apply(s.controls_shared, s.result.actions);
    if (s.recording) s.recording->controls(s.result.actions, t_start);
    record.layers = s.controls->layers();
    render::RenderTarget& target = s.overlay->target;
    s.overlay->renderer.show(record.layers & 1, record.layers & 2, record.layers & 4);
    target.bind();
    if (frame) {
      s.show_frame(frame, t_start, record);
    } else {
      s.show_no_video(record);
    }
    s.context.finish();
    const std::int64_t t_composed = s.clock.now_ns();
    stages.render.record(t_composed - t_start);
    s.result.gl_errors += s.context.gl_error();
    if (s.options.window) (void)s.context.present(target);
    stages.swap.record(s.clock.now_ns() - t_composed);
    s.controls_shared.light.store(static_cast<std::uint8_t>(core::status_light(record.reason)),
                                  std::memory_order_release);
    if (s.igtl) s.igtl->overlay(record.reason, t_composed);
    record.t_composed_ns = t_composed;
    ++s.drawn;
    if (s.options.snapshot_every > 0 && s.drawn % s.options.snapshot_every == 0)
      write_snapshot(target, s.drawn, s.options.out_dir);
    ++s.result.frames;
    ++s.result.frames_by_reason[static_cast<std::size_t>(record.reason)];
    if (s.frame_log) s.frame_log->push(record);
    if (s.recording) {
      s.recording->screen(record);
      if (!s.told_record_stop)
        if (auto why = s.recording->recorder().stopped_why()) {
          spdlog::error("{}", *why);  // once; the loop goes on without the recording
          s.told_record_stop = true;
        }
    }
    return true;
  }
}

core::Result<RunResult> RunLoop::finish() {
  State& s = *s_;
  RunResult& result = s.result;
  result.ended_ns = s.clock.now_ns();
  s.on_clock.reset();  // the joins below are waits the clock cannot see
  s.service.notify("STOPPING=1");
  if (s.frame_log) {
    result.frame_log_lost = s.frame_log->lost();
    if (auto st = s.frame_log->close(); !st) result.frame_log_error = st.error().message;
  }
  if (s.controls_thread) {
    s.controls_thread->stop();
    for (const LightChange& c : s.controls_thread->light_changes()) result.lights.emplace_back(c.t_ns, c.light);
    result.control_device_losses = s.controls_thread->device_losses();
  }
  s.stop_threads();
  s.supervisor->shutdown();
  StageHistograms& stages = result.stages;
  stages.byte_to_sample = s.tracker_stages.byte_to_sample;
  stages.sample_to_filter = s.tracker_stages.sample_to_filter;
  stages.tracker_period = s.tracker_stages.tracker_period;
  stages.reply_period = s.tracker_stages.reply_period;
  for (auto* r : {&s.tracker_report, &s.camera_report, &s.controls_report}) {
    result.realtime.applied.insert(result.realtime.applied.end(), r->applied.begin(), r->applied.end());
    result.realtime.refused.insert(result.realtime.refused.end(), r->refused.begin(), r->refused.end());
  }
  if (s.recording) {
    if (auto st = s.recording->stop(); !st) result.record_error = st.error().message;
    result.recorded = s.recording->recorder().counters().messages;
    result.record_dropped = s.recording->recorder().counters().dropped;
  }
  if (s.igtl) result.igtl = s.igtl->server().counters();
  result.noise.push_back(
      {s.scene.camera_sensor, "camera sensor", s.shared->camera.noise, s.filters.for_tool(s.scene.camera_sensor)});
  if (!s.scene.instrument.empty())
    result.noise.push_back(
        {s.scene.instrument, "instrument", s.shared->instrument.noise, s.filters.for_tool(s.scene.instrument)});
  result.link = s.supervisor->counters();
  result.capture = s.capture->counters();
  result.slot_overwritten = s.slot->overwritten() + s.superseded;
  if (s.video.painter_error && !s.video.painter_error->empty()) return core::invalid(*s.video.painter_error);
  return std::move(result);
}

core::Status check_lockstep(const SceneConfig& scene, bool replay) {
  const auto refuse = [&](const std::string& field, const std::string& device) {
    return core::invalid(scene.path + ": " + field + " '" + device +
                         "' is a real device, and a lockstep clock drives simulated devices only");
  };
  if (replay) return {};  // the recording's tracker, video and controls
  if (scene.tracker_device.rfind("sim:", 0) != 0) return refuse("tracker.device", scene.tracker_device);
  if (scene.video_device != "sim" && scene.video_device.rfind("sim:", 0) != 0)
    return refuse("video.device", scene.video_device);
  if (scene.controls.foot_switch && scene.controls.foot_switch->device != "sim")
    return refuse("controls.foot_switch.device", scene.controls.foot_switch->device);
  if (scene.controls.gpio && scene.controls.gpio->device != "sim")
    return refuse("controls.gpio.device", scene.controls.gpio->device);
  return {};
}

core::Result<RunResult> run_scene(const SceneConfig& scene, SceneAssets& assets, render::EglContext& context,
                                  const RunOptions& options) {
  auto loop = RunLoop::start(scene, assets, context, options);
  if (!loop) return loop.error();
  while (loop.value()->step()) {
  }
  return loop.value()->finish();
}

}  // namespace lapnav::appliance
