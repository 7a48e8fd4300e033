#pragma once
// The frame log, frames.csv: one row per screen the unit showed (the latency rig reads
// it), written while the unit runs. The render thread hands each screen's record to a
// preallocated queue and never waits; a writer thread at normal priority appends the rows and
// flushes them every 200 ms. So a run that dies keeps what it showed until then, and the memory
// is the same after hours as after a minute. A record the queue has no room for (the disk
// stalled for a minute) is lost and counted.
//
// Columns: t_s (since the run began), t_composed_ns and t_capture_ns (CLOCK_MONOTONIC; 0 for a
// "no video" screen), sequence, video, shown, reason, layers (volume+labels+tools: those
// drawn), pose_age_ms, sensor_x_mm, sensor_y_mm, sensor_z_mm (the pose drawn with), error_px,
// error_mm, max_error_px, tracker_px, timing_px, calibration_px (simulated runs),
// sensor_noise_mm and sensor_noise_deg (the camera sensor's noise per axis as its filter has
// learned it), noise_warning (1: the HUD warned of a noisy field); empty: none.
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <semaphore>
#include <string>
#include <thread>
#include <vector>

#include "lapnav/core/pipeline/overlay_gate.hpp"
#include "lapnav/core/pipeline/spsc_queue.hpp"
#include "lapnav/core/result.hpp"

namespace lapnav::appliance {

// One screen the unit showed.
struct FrameRecord {
  std::int64_t t_composed_ns = 0;
  std::int64_t t_capture_ns = 0;  // 0 for a "no video" screen
  std::uint32_t sequence = 0;
  bool video = false;
  core::HideReason reason = core::HideReason::none;  // none: the overlay was drawn
  double pose_age_ms = 0;
  std::uint8_t layers = 0;  // the overlay's layers shown: 1 volume, 2 labels, 4 tools
  // The camera sensor's position the frame was drawn with (T_field_sensor at the capture time),
  // NaN without a pose; for the latency rig, which steps the pose and looks for it.
  double sensor_mm[3] = {NAN, NAN, NAN};
  // Simulated runs, over the plan's targets in view (NaN when hidden or none in view).
  double error_px = NAN, error_mm = NAN, max_error_px = NAN;
  double tracker_px = NAN, timing_px = NAN, calibration_px = NAN;
  double sensor_noise_mm = NAN, sensor_noise_deg = NAN;
  bool noise_warning = false;
};

class FrameLog {
 public:
  // Creates (or truncates) the file, writes the header and starts the writer.
  static core::Result<std::unique_ptr<FrameLog>> open(const std::string& path, std::int64_t started_ns);
  FrameLog(const FrameLog&) = delete;
  FrameLog& operator=(const FrameLog&) = delete;
  ~FrameLog();

  void push(const FrameRecord& record) { lost_ += !queue_.push(record); }  // the render thread only
  // Writes what is queued and closes the file; a failure to write (a full disk) by name.
  core::Status close();
  std::uint64_t lost() const { return lost_; }  // the render thread's count

 private:
  static constexpr std::size_t kQueueLength = 4096;  // 160 s at 25 fps, 68 s at 60
  FrameLog(std::FILE* file, std::string path, std::int64_t started_ns);
  void write_rows();  // the writer thread
  std::FILE* file_;
  std::string path_;
  std::int64_t started_ns_;
  core::SpscQueue<FrameRecord> queue_{kQueueLength};
  std::atomic<bool> stop_{false};
  std::binary_semaphore wake_{0};
  std::uint64_t lost_ = 0;
  std::string write_error_;  // the writer's; read after the join
  std::thread writer_;
};

// What the error plot takes from a frame log: each row's run time, whether the overlay was
// shown, and its mean and worst target error (NaN where empty).
struct LoggedError {
  double t_s = 0;
  bool shown = false;
  double error_px = NAN, max_error_px = NAN;
};
core::Result<std::vector<LoggedError>> read_logged_errors(const std::string& path);

}  // namespace lapnav::appliance
