#pragma once
// What `lapnav run --record DIR` keeps (docs/recording.md "Streams"): before the devices open,
// the scene, every file it names and the CT's identity as attachments; then from each thread
// what it sees. The camera thread: every frame as captured. The tracker thread: the port's
// bytes (the link's RecordingSerialPort), every sample, the filter's state after it, and the
// link's state changes. The camera thread: the capture device's losses and reconnects. The render
// thread: the frame log's row for each screen, the overlay's changes (shown, or hidden and why)
// and the controls' actions. Every call only queues (session_recorder.hpp).
#include <array>
#include <atomic>
#include <memory>
#include <string>
#include <string_view>

#include "lapnav/appliance/frame_log.hpp"
#include "lapnav/appliance/scene_assets.hpp"
#include "lapnav/appliance/scene_config.hpp"
#include "lapnav/camera/frame_source.hpp"
#include "lapnav/core/pipeline/controls.hpp"
#include "lapnav/core/time/tool_tracking.hpp"
#include "lapnav/emtracker/tracker.hpp"
#include "lapnav/record/session_recorder.hpp"
#include "lapnav/record/tracker_messages.hpp"

namespace lapnav::appliance {

inline constexpr const char* kFrameLogTopic = "/lapnav/frames";
inline constexpr const char* kEventsTopic = "/lapnav/events";
inline constexpr const char* kFilterTopicPrefix = "/filter/";

class RunRecording {
 public:
  // Creates DIR (which must not exist) and attaches the scene's files; `command` describes the run.
  static core::Result<std::unique_ptr<RunRecording>> start(const std::string& dir, const SceneConfig& scene,
                                                           const SceneAssets& assets, const std::string& command,
                                                           std::int64_t t_ns);
  record::SessionRecorder& recorder() { return *recorder_; }

  void open_video(const camera::Negotiated& mode);                                  // before the camera thread starts
  void frame(const camera::Frame& f);                                               // the camera thread
  void video(const camera::CaptureCounters& counters, bool up, std::int64_t t_ns);  // the camera thread
  // The tracker thread: a sample, the filter's update for it, and the link's counters after a poll.
  void sample(const core::ToolSample& s);
  void filtered(std::string_view tool, const core::TrackingUpdate& update, std::int64_t t_receive_ns);
  void link(const emtracker::LinkCounters& counters, bool up, std::int64_t t_ns);
  void screen(const FrameRecord& record);  // the render thread, each screen
  // The render thread: the controls' actions applied so far.
  void controls(const std::array<std::uint32_t, core::kControlActions>& actions, std::int64_t t_ns);
  core::Status stop();

 private:
  explicit RunRecording(std::unique_ptr<record::SessionRecorder> recorder);
  void event(std::int64_t t_ns, const char* json, int length);
  // A device up or down, with its losses and reconnects so far.
  void device_state(std::int64_t t_ns, const char* device, bool up, const char* losses_key, std::uint64_t losses,
                    std::uint64_t reconnects);

  std::unique_ptr<record::SessionRecorder> recorder_;
  struct FilterChannel {
    std::string tool;
    record::SessionRecorder::ChannelId channel = 0;
    std::uint32_t sequence = 0;  // the tool's samples through its filter
  };
  record::SessionRecorder::ChannelId video_ = 0, frames_, events_;
  record::TrackerRecording tracker_;
  std::array<FilterChannel, 2> filters_{};  // the camera sensor's and the instrument's, opened as they come
  std::atomic<std::uint32_t> event_sequence_{0};
  std::uint32_t frame_log_sequence_ = 0;
  // What changed is an event: the tracker thread's and the render thread's last seen.
  std::uint64_t link_losses_ = 0, reconnects_ = 0;
  bool link_up_ = false, have_link_ = false;
  std::uint64_t video_losses_ = 0, video_reconnects_ = 0;
  bool video_up_ = true;
  std::array<std::uint32_t, core::kControlActions> actions_{};
  core::HideReason reason_ = core::HideReason::none;
  bool have_screen_ = false;
};

}  // namespace lapnav::appliance
