#pragma once
// What `lapnav run` says about a run: the summary printed at exit, the metrics JSON (issue 8's
// keys: frames, fps, latency_ms, jitter_ms, overlay_error_px, overlay_error_mm, hidden_fraction,
// dropped_frames, rss_mb, and the per-stage histograms, counters and real-time report), and, for
// simulated runs, the error against run time as CSV and as a PNG plot drawn with the render layer.
#include <nlohmann/json.hpp>
#include <string>

#include "run_loop.hpp"

namespace lapnav::app {

nlohmann::json run_metrics(const SceneConfig& scene, const RunResult& run);
void print_run_summary(const SceneConfig& scene, const RunResult& run, const nlohmann::json& metrics);
// One row per screen shown (the frame log the latency rig reads): t_s (since the run began),
// t_composed_ns and t_capture_ns (CLOCK_MONOTONIC; 0 for a "no video" screen), sequence, video,
// shown, reason, layers (volume+labels+tools: those drawn), pose_age_ms, sensor_x_mm, sensor_y_mm, sensor_z_mm (the pose drawn with),
// error_px, error_mm, max_error_px, tracker_px, timing_px, calibration_px (simulated runs).
core::Status write_frames_csv(const std::string& path, const RunResult& run);
// The poses captured at the surgeon's press: t_capture_ns, sequence, x_mm, y_mm, z_mm, qw, qx,
// qy, qz (T_field_sensor, w >= 0), image (the frame's PNG, or empty).
core::Status write_captured_csv(const std::string& path, const RunResult& run);
// The per-frame overlay error against run time, with the hidden frames marked in red; drawn in
// the GL context current on this thread.
core::Status write_error_plot(const std::string& path, const RunResult& run);

}  // namespace lapnav::app
