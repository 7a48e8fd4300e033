#pragma once
// The device side of the real-time loop (run_loop.hpp): what the tracker and camera threads run,
// and what they share with the render thread.
//   tracker thread  LinkSupervisor::poll -> PoseFilter::update -> the tool's PoseHistory, under a
//                   mutex held only for a push or a query (never across I/O);
//   camera thread   CaptureSupervisor::next -> a copy into the latest-frame slot, the driver's
//                   buffer handed straight back.
#include <array>
#include <atomic>
#include <memory>
#include <mutex>
#include <semaphore>
#include <string>

#include "lapnav/appliance/filter_config.hpp"
#include "lapnav/appliance/run_result.hpp"
#include "lapnav/appliance/scene_assets.hpp"
#include "lapnav/camera/capture_supervisor.hpp"
#include "lapnav/core/pipeline/latest_slot.hpp"
#include "lapnav/core/pipeline/overlay_gate.hpp"
#include "lapnav/core/time/pose_history.hpp"
#include "lapnav/emtracker/link_supervisor.hpp"
#include "lapnav/emtracker/poll_schedule.hpp"
#include "lapnav/hal/realtime.hpp"

namespace lapnav::appliance {

class RunRecording;
class IgtlFeed;

// Where the device threads' news goes besides the render thread; each may be null.
struct LoopOutputs {
  RunRecording* recording = nullptr;  // the session recording (run_recording.hpp)
  IgtlFeed* igtl = nullptr;           // the OpenIGTLink server (run_igtl.hpp)
};

// The unit's threads (docs/architecture.md "Threads": declared in one table). The tracker outranks the camera, which
// outranks the renderer: a late pose costs every later frame, a late frame only itself.
constexpr hal::ThreadSpec kTrackerThread{"lapnav-tracker", 80, -1};
constexpr hal::ThreadSpec kCameraThread{"lapnav-camera", 70, -1};
constexpr hal::ThreadSpec kRenderThread{"lapnav-render", 60, -1};

inline hal::ThreadSpec as_configured(hal::ThreadSpec spec, const SceneConfig& scene) {
  if (!scene.fifo) spec.fifo_priority = 0;
  return spec;
}

// One tool's tracking state, shared by the tracker thread (writes) and the render thread (reads).
struct TrackedTool {
  explicit TrackedTool(const core::PoseFilterConfig& c)
      : history(256, c.horizon_ns, c.smoothing_steps) {}  // 6 s at 40 Hz
  core::PoseHistory history;
  std::optional<std::int64_t> newest_t_ns;
  std::optional<double> newest_rms_mm;
  std::int64_t newest_receive_ns = 0;
  core::FilterNoise noise;  // its filter's, after the newest sample
};

// What the render thread takes from the tracker's side for one frame.
struct TrackingAtFrame {
  core::OverlayGateInput gate;
  core::PoseAnswer instrument;
  std::int64_t newest_receive_ns = 0;  // the camera sensor's newest reply's last byte
  core::FilterNoise camera_noise, instrument_noise;
};

struct SharedTracking {
  SharedTracking(const core::PoseFilterConfig& camera_filter, const core::PoseFilterConfig& instrument_filter)
      : camera(camera_filter), instrument(instrument_filter) {}
  // The poses for a frame at t_pose, and what the gate needs beside them: copies, under the lock.
  TrackingAtFrame at(std::int64_t t_pose, bool calibrated, bool with_instrument) {
    TrackingAtFrame a;
    a.gate.calibrated = calibrated;
    a.gate.t_frame_ns = t_pose;
    std::lock_guard lock(mutex);
    a.gate.pose = camera.history.at(t_pose);
    a.gate.newest_measurement_ns = camera.newest_t_ns;
    a.gate.newest_rms_mm = camera.newest_rms_mm;
    a.gate.link_up = link_up;
    a.newest_receive_ns = camera.newest_receive_ns;
    a.camera_noise = camera.noise;
    if (with_instrument) a.instrument = instrument.history.at(t_pose), a.instrument_noise = instrument.noise;
    return a;
  }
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

// The scene's video device: the simulated card filmed by the scene camera (sim:scene, with each
// frame's exposure time logged for scoring), or what make_video_source opens.
core::Result<VideoInput> open_video(const SceneConfig& scene, const SceneAssets& assets, ExposureLog& exposures,
                                    const hal::Clock& clock);

void tracker_loop(emtracker::LinkSupervisor& link, emtracker::PollSchedule schedule, const SceneConfig& scene,
                  const FilterSettings& filters, SharedTracking& shared, StageHistograms& stages,
                  core::PoseFilterCounters& filter_counters, hal::RealtimeReport& report, const std::atomic<bool>& stop,
                  const hal::Clock& clock, LoopOutputs out);

// `superseded` counts the frames never put in the slot, because a newer one was there at once.
void camera_loop(camera::CaptureSupervisor& capture, core::LatestSlot<VideoFrame>& slot,
                 std::counting_semaphore<>& ready, std::uint64_t& superseded, const SceneConfig& scene,
                 hal::RealtimeReport& report, const std::atomic<bool>& stop, const hal::Clock& clock, LoopOutputs out);

}  // namespace lapnav::appliance
