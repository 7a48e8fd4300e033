#pragma once
// What `lapnav run` says about a run: the summary printed at exit, the metrics JSON (docs/formats.md "Run metrics"'s
// keys: frames, fps, latency_ms, jitter_ms, overlay_error_px, overlay_error_mm, hidden_fraction,
// dropped_frames, rss_mb, and the per-stage histograms, counters and real-time report), and, for
// simulated runs, the error against run time as a PNG plot drawn with the render layer.
#include <nlohmann/json.hpp>
#include <string>

#include "lapnav/appliance/run_result.hpp"
#include "lapnav/appliance/scene_config.hpp"

namespace lapnav::appliance {

nlohmann::json run_metrics(const SceneConfig& scene, const RunResult& run);
void print_run_summary(const SceneConfig& scene, const RunResult& run, const nlohmann::json& metrics);
// The poses captured at the surgeon's press: t_capture_ns, sequence, x_mm, y_mm, z_mm, qw, qx,
// qy, qz (T_field_sensor, w >= 0), image (the frame's PNG, or empty).
core::Status write_captured_csv(const std::string& path, const RunResult& run);
// The per-frame overlay error against run time, from the run's frame log (frame_log.hpp), with
// the hidden frames marked in red; drawn in the GL context current on this thread.
core::Status write_error_plot(const std::string& path, const std::string& frame_log, const RunResult& run);

}  // namespace lapnav::appliance
