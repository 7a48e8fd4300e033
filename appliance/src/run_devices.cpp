#include "lapnav/appliance/run_devices.hpp"

#include "lapnav/appliance/run_igtl.hpp"
#include "lapnav/appliance/run_recording.hpp"

#include "lapnav/appliance/video_source.hpp"
#include "lapnav/camera/v4l2_capture.hpp"
#include "lapnav/core/time/tool_tracking.hpp"
#include "lapnav/sim/scene_camera.hpp"

namespace lapnav::appliance {
namespace {

// The simulated laparoscope's liver: few triangles, because the scene camera paints on the same
// cores as the unit draws (bench_liver_scene times it); the shading hides the facets.
constexpr std::size_t kSceneCameraTriangles = 6000;

}  // namespace

core::Result<VideoInput> open_video(const SceneConfig& scene, const SceneAssets& assets, ExposureLog& exposures,
                                    const hal::Clock& clock) {
  VideoInput in;
  if (scene.video_device == "sim:scene") {
    const sim::World& world = *assets.world;
    sim::SceneCameraFeed feed = sim::scene_camera_feed(world.phantom(), world.config().lens,
                                                       [&world](std::int64_t t) { return world.T_camera_ct(t); },
                                                       {.triangle_budget = kSceneCameraTriangles});
    in.painter_error = feed.error;
    sim::FramePainter painter = [paint = std::move(feed.painter), &exposures](
                                    std::span<std::uint8_t> image, const v4l2_pix_format& fmt, std::uint32_t sequence,
                                    std::int64_t t_ns) {
      exposures.record(sequence, t_ns);
      return paint(image, fmt, sequence, t_ns);
    };
    in.device = std::make_unique<sim::SimCaptureCard>(clock, scene.world->video, std::move(painter));
    in.capture = std::make_unique<camera::V4l2Capture>(*in.device, clock, scene.video_device);
    return in;
  }
  auto source = make_video_source(scene.video_device, clock);
  if (!source) return source.error();
  in.device = std::move(source.value().device);
  in.capture = std::move(source.value().capture);
  return in;
}

void tracker_loop(emtracker::LinkSupervisor& link, emtracker::PollSchedule schedule, const SceneConfig& scene,
                  const FilterSettings& filters, SharedTracking& shared, StageHistograms& stages,
                  core::PoseFilterCounters& filter_counters, hal::RealtimeReport& report, const std::atomic<bool>& stop,
                  const hal::Clock& clock, LoopOutputs out) {
  hal::setup_this_thread(as_configured(kTrackerThread, scene), report);
  core::PoseFilter camera_filter(filters.for_tool(scene.camera_sensor)),
      instrument_filter(filters.for_tool(scene.instrument));
  std::array<core::ToolSample, emtracker::kMaxToolsPerFrame> buf;
  std::optional<std::int64_t> previous_sample_ns, previous_receive_ns;
  while (!stop.load(std::memory_order_relaxed)) {
    const std::int64_t polled = clock.now_ns();
    const std::size_t n = link.poll(buf);
    const std::int64_t decoded = clock.now_ns();
    const bool up = link.state() == emtracker::LinkSupervisor::State::tracking;
    for (std::size_t i = 0; i < n; ++i) {
      const core::ToolSample& s = buf[i];
      if (out.recording) out.recording->sample(s);
      const bool is_camera = s.tool_name() == scene.camera_sensor;
      if (!is_camera && (scene.instrument.empty() || s.tool_name() != scene.instrument)) continue;
      core::PoseFilter& filter = is_camera ? camera_filter : instrument_filter;
      stages.byte_to_sample.record(decoded - s.t_receive_ns);
      const core::TrackingUpdate update = core::filter_sample(filter, s);
      if (out.recording) out.recording->filtered(s.tool_name(), update, s.t_receive_ns);
      if (out.igtl) out.igtl->sample(is_camera, s, update);
      {
        std::lock_guard lock(shared.mutex);
        TrackedTool& tool = is_camera ? shared.camera : shared.instrument;
        if (core::record(tool.history, update)) {
          tool.newest_t_ns = s.t_sample_ns;
          tool.newest_rms_mm = s.quality;
          tool.newest_receive_ns = s.t_receive_ns;
        }
        tool.noise = filter.noise();
        shared.link_up = up;
      }
      stages.sample_to_filter.record(clock.now_ns() - decoded);
      if (is_camera) {
        if (previous_sample_ns) stages.tracker_period.record(s.t_sample_ns - *previous_sample_ns);
        if (previous_receive_ns) stages.reply_period.record(s.t_receive_ns - *previous_receive_ns);
        previous_sample_ns = s.t_sample_ns;
        previous_receive_ns = s.t_receive_ns;
      }
    }
    if (n == 0) {
      std::lock_guard lock(shared.mutex);
      shared.link_up = up;
    }
    if (out.recording) out.recording->link(link.counters(), up, clock.now_ns());
    if (out.igtl) out.igtl->link(up, clock.now_ns());
    clock.sleep_until_ns(schedule.after_poll(polled, link.repeated_frame(), clock.now_ns()));
  }
  filter_counters = camera_filter.counters();
}

void camera_loop(camera::CaptureSupervisor& capture, core::LatestSlot<VideoFrame>& slot,
                 std::counting_semaphore<>& ready, std::uint64_t& superseded, const SceneConfig& scene,
                 hal::RealtimeReport& report, const std::atomic<bool>& stop, const hal::Clock& clock, LoopOutputs out) {
  hal::setup_this_thread(as_configured(kCameraThread, scene), report);
  while (!stop.load(std::memory_order_relaxed)) {
    auto f = capture.next(50);
    if (out.recording) out.recording->video(capture.counters(), !capture.reconnecting(), clock.now_ns());
    if (!f) continue;
    // Frames ready at once (queued while the devices opened, or behind a stall): only the newest
    // goes to the render thread, so which frame is drawn does not depend on how the threads
    // interleave, and a replay draws what the recording did. Only those captured before the
    // first was handed over: a device slower to give each frame than its period (a simulated
    // one under a sanitizer) must not keep the loop taking frames.
    for (const std::int64_t first_dequeued = f->t_dequeued_ns; f->t_capture_ns < first_dequeued;) {
      auto newer = capture.next(0);
      if (!newer) break;
      if (out.recording) out.recording->frame(*f);
      if (out.igtl) out.igtl->frame(*f);
      (void)capture.release(*f);
      ++superseded;
      f = newer;
    }
    VideoFrame& back = slot.back();
    if (f->data.size() <= back.bytes.size()) {
      std::copy(f->data.begin(), f->data.end(), back.bytes.begin());
      back.size = f->data.size();
      back.frame = *f;
      slot.publish();
      ready.release();
      clock.notify_event();  // the render thread may be waiting on the clock for it
    }
    if (out.recording) out.recording->frame(*f);  // a copy into the recorder's queue
    if (out.igtl) out.igtl->frame(*f);            // a copy when an image is due
    (void)capture.release(*f);
  }
}

}  // namespace lapnav::appliance
