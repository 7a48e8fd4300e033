#pragma once
// `lapnav run --replay DIR` (docs/recording.md "Replay"): a session recording in place of the
// scene's tracker and video, through the unit's unchanged drivers.
//   tracker  the recorded bytes, played to the real driver through a pty (sim/serial_replay.hpp);
//   video    the recorded frames, through the simulated capture card: each frame with its
//            recorded sequence number and capture time, ready when the recording's driver
//            dequeued it; the pixels read from the file as the card needs them, by a thread of
//            their own a few frames ahead;
//   controls the recorded actions (foot switch, buttons), each pressed for the screen that
//            applied it, in place of the scene's devices.
// Every time is the recording's plus the offset the tracker's replay takes at the driver's first
// command, so tracker and video keep their recorded order. A replay on the lockstep clock of a
// recording made on it composes the recorded screens exactly; at recorded timing on the wall clock
// as closely as the machine's timing allows.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "lapnav/appliance/run_controls.hpp"
#include "lapnav/appliance/scene_config.hpp"
#include "lapnav/appliance/video_source.hpp"
#include "lapnav/core/result.hpp"
#include "lapnav/hal/clock.hpp"
#include "lapnav/sim/serial_replay.hpp"
#include "lapnav/sim/sim_capture_card.hpp"

namespace lapnav::appliance {

// A recorded action of the controls (a `control` event), on the recording's clock.
struct ControlPress {
  std::int64_t t_ns = 0;
  std::size_t action = 0;  // a core::ControlAction
};

class SessionReplay {
 public:
  // Reads what the replay needs from DIR's recording (cut short or whole) and checks that it
  // fits `scene`; every refusal is one sentence starting with "--replay DIR".
  static core::Result<std::unique_ptr<SessionReplay>> open(const std::string& dir, const SceneConfig& scene);
  ~SessionReplay();
  SessionReplay(const SessionReplay&) = delete;
  SessionReplay& operator=(const SessionReplay&) = delete;

  std::size_t recorded_screens() const { return screens_; }
  std::size_t recorded_frames() const { return schedule_.size(); }
  const std::string& recording() const { return file_; }

  // The tracker's replay, served on `clock` from a thread of its own: the path its driver opens.
  core::Result<std::string> start_tracker(const hal::Clock& clock);
  // The video's replay, timed on `clock`.
  VideoSource open_video(const hal::Clock& clock);

  // The render thread, before it applies the controls: counts the recorded actions due by `now_ns`.
  void press_controls(ControlsShared& shared, std::int64_t now_ns);

  // Where the tracker's driver strayed from the recording before `t_ns` (the run's end: a
  // replay's shutdown is not the recording's); empty when it did not.
  std::string tracker_diverged(std::int64_t before_ns) const;
  // Frames the card asked for that the file did not give (a recording damaged between passes).
  std::uint64_t frames_missing() const { return missing_.load(); }

 private:
  struct Pixels {
    std::uint32_t sequence = 0;
    std::int64_t t_capture_ns = 0;  // on the recording's clock
    std::vector<std::uint8_t> bytes;
  };
  class Feeder;

  SessionReplay() = default;
  std::optional<sim::ScheduledFrame> scheduled(std::size_t index) const;
  std::size_t paint(std::span<std::uint8_t> image, std::uint32_t sequence, std::int64_t t_ns);
  void stop_threads();

  std::string file_;
  std::vector<sim::RecordedSerialEvent> serial_;
  std::vector<sim::ScheduledFrame> schedule_;  // on the recording's clock
  std::size_t screens_ = 0;
  std::vector<ControlPress> presses_;
  std::size_t next_press_ = 0;
  camera::Negotiated mode_;  // the recorded video's

  std::unique_ptr<sim::SerialReplay> tracker_;
  std::atomic<bool> stop_{false};
  std::thread tracker_thread_, feeder_thread_;
  // The feeder's frames, in the file's order, for the card's painter.
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Pixels> ahead_;
  bool fed_all_ = false;
  std::atomic<std::uint64_t> missing_{0};
};

}  // namespace lapnav::appliance
