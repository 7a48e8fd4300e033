#pragma once
// What a run of the loop is asked for (RunOptions) and what it gives back (RunResult): the
// screens shown and why the overlay was hidden, the stages' histograms, the error against the
// simulator's truth, the devices' counters and the real-time report.
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "lapnav/camera/frame.hpp"
#include "lapnav/core/filter/pose_filter.hpp"
#include "lapnav/core/pipeline/controls.hpp"
#include "lapnav/core/pipeline/log_histogram.hpp"
#include "lapnav/core/pipeline/overlay_gate.hpp"
#include "lapnav/core/volume/labels.hpp"
#include "lapnav/emtracker/tracker.hpp"
#include "lapnav/hal/clock.hpp"
#include "lapnav/hal/realtime.hpp"
#include "lapnav/igtl/server.hpp"

namespace lapnav::appliance {

class SessionReplay;

struct RunOptions {
  std::optional<long> frames;
  std::optional<double> duration_s;
  bool window = false;                 // present in an X11 window, else headless
  int snapshot_every = 0;              // 0: none
  std::string out_dir;                 // the frame log (frames.csv), snapshots and captured frames; empty: none
  bool (*stop_requested)() = nullptr;  // polled once a frame: true ends the run (a signal)
  hal::RealtimeReport realtime;        // what was set up before the run (the heap), for its report
  // The loop's time and its devices': the monotonic clock, or a sim::LockstepClock for a run of
  // simulated devices only, whose threads then all step it.
  const hal::Clock* clock = &hal::monotonic_clock();
  std::string record_dir;  // a session recording into this new folder (run_recording.hpp); empty: none
  std::string command;     // the run's command line, for the recording
  // The tracker and the video from a session recording instead of the scene's devices
  // (session_replay.hpp); it outlives the run.
  SessionReplay* replay = nullptr;
  // Serve OpenIGTLink on this port (the scene's openigtlink settings, or their defaults, else).
  std::optional<int> igtl_port;
};

// The stages of the loop (docs/architecture.md "The real-time loop"), each stamped (milliseconds in the report).
struct StageHistograms {
  core::LatencyHistogram byte_to_sample;     // the reply's last byte -> the sample decoded
  core::LatencyHistogram sample_to_filter;   // decoded -> filtered and in the history
  core::LatencyHistogram capture_to_render;  // the frame's capture time -> its render starts
  core::LatencyHistogram render;             // compose, to the GPU's finish
  core::LatencyHistogram swap;               // present (window) or nothing (headless)
  core::LatencyHistogram latency;            // a tracker reply's last byte -> the first frame composed with it
  core::LatencyHistogram render_period;      // between render starts
  core::LatencyHistogram jitter;             // |render period - the video's frame period|
  core::LatencyHistogram tracker_period;     // between the camera sensor's samples (device time)
  core::LatencyHistogram reply_period;       // between the arrivals of its new samples: what `latency` waits on
};

// A pose taken at the surgeon's press (controls: capture_pose): the camera sensor's pose at the
// frame's capture time, and the frame, for a calibration station.
struct CapturedPose {
  std::int64_t t_capture_ns = 0;
  std::uint32_t sequence = 0;
  core::Pose T_field_sensor;
  std::string image;  // the frame's PNG in --out, or empty
};

struct RunResult {
  std::uint64_t frames = 0;                                          // screens shown
  std::array<std::uint64_t, core::kHideReasons> frames_by_reason{};  // [none]: the overlay drawn
  std::uint64_t frame_log_lost = 0;                                  // rows the frame log had no room for
  std::string frame_log_error;                                       // writing frames.csv failed: what and where
  std::uint64_t recorded = 0, record_dropped = 0;                    // the session recording's messages
  std::string record_error;                                          // the recording stopped early: why
  StageHistograms stages;
  // Simulated runs: the error of every target in view in every shown frame, and each frame's
  // mean of its parts (sim/overlay_truth.hpp).
  core::LogHistogram error_px{1e-4}, error_mm{1e-5};
  core::LogHistogram tracker_px{1e-4}, timing_px{1e-4}, calibration_px{1e-4};
  emtracker::LinkCounters link;
  camera::CaptureCounters capture;
  core::PoseFilterCounters filter;
  std::uint64_t slot_overwritten = 0;  // frames captured but never drawn
  double video_fps = 0;
  std::string video_mode;  // as negotiated
  std::int64_t started_ns = 0, ended_ns = 0;
  hal::RealtimeReport realtime;
  std::string gl_description;
  std::uint64_t gl_errors = 0;  // frames after which GL reported an error (a bug if ever non-zero)
  // The volume layer's CT voxels (patient.volume_crop), and the CT's size; none: no layer or crop.
  std::optional<core::IndexBox> volume_crop;
  std::array<std::size_t, 3> ct_size{};
  // The controls: actions applied, poses captured, status lights lit (with their times).
  std::array<std::uint32_t, core::kControlActions> actions{};
  std::vector<CapturedPose> captured;
  std::vector<std::pair<std::int64_t, core::StatusLight>> lights;
  std::uint64_t control_device_losses = 0;
  // Each tool's measurement noise at the end (the camera sensor, then the instrument if the
  // scene has one), with its filter's settings; screens on which the HUD warned of a noisy field.
  struct ToolNoise {
    std::string tool, role;
    core::FilterNoise noise;
    core::PoseFilterConfig config;
  };
  std::vector<ToolNoise> noise;
  std::uint64_t noise_warning_frames = 0;
  // The OpenIGTLink server's port and counts, when it served.
  std::optional<int> igtl_port;
  igtl::ServerCounters igtl;
};

}  // namespace lapnav::appliance
