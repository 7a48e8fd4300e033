#pragma once
// Whether the overlay may be drawn on a video frame, and if not, why (docs/architecture.md "Safety rules":
// no stale overlay). The render thread asks once per frame with what it knows at that moment:
//   - no calibration (lens, hand-eye or registration missing): hidden;
//   - the tracker link down (reconnecting after a cable pull): hidden;
//   - the pose history's answer for the frame's capture time: none (no data yet, the tool not
//     seen, the frame older than the history, or the stream later than the prediction horizon);
//   - the pose's age: how far past the newest measurement it is predicted; over the scene's
//     limit (default 100 ms) it is stale;
//   - its flags: rejected by the filter's innovation gate, not yet confirmed by a measurement
//     after the filter restarted (one sample is never drawn on its own), partially out of the
//     tracker's volume;
//   - the device's newest RMS (NDI quality) over the scene's limit;
//   - a tool missing at the frame's time because it was out of the volume is said as such.
// The first reason that applies is given, in the order above. Pure and allocation-free.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

#include "lapnav/core/filter/filtered_pose.hpp"
#include "lapnav/core/tool_sample.hpp"

namespace lapnav::core {

enum class HideReason : std::uint8_t {
  none,
  no_calibration,
  tracker_link_down,
  no_tracker_data,
  tool_missing,
  out_of_volume,
  frame_too_old,
  pose_stale,
  gate_rejected,
  pose_unconfirmed,
  partially_out,
  high_rms,
  no_video,      // not the gate's: the loop's, when no frame came within the scene's video timeout
  switched_off,  // nor this: the surgeon switched the overlay off (foot switch, button)
};
inline constexpr std::size_t kHideReasons = static_cast<std::size_t>(HideReason::switched_off) + 1;

// The banner's sentence for each reason, and its name in reports (pose_stale, ...).
std::string_view describe(HideReason r);
std::string_view name(HideReason r);

struct OverlayGateConfig {
  std::int64_t max_pose_age_ns = 100'000'000;
  double max_rms_mm = 1.0;  // the Aurora's RMS of a well-placed 6DOF sensor is ~0.1 mm
};

struct OverlayGateInput {
  bool calibrated = false;
  bool link_up = false;
  std::int64_t t_frame_ns = 0;                        // the video frame's capture time
  PoseAnswer pose;                                    // the pose history's answer at t_frame_ns
  std::optional<std::int64_t> newest_measurement_ns;  // the camera tool's newest sample time
  std::optional<double> newest_rms_mm;                // and its RMS
};

struct OverlayDecision {
  HideReason reason = HideReason::none;
  double pose_age_ms = 0;  // t_frame - newest measurement, >= 0 (0 when interpolated); NaN with no data
  bool shown() const { return reason == HideReason::none; }
};

OverlayDecision decide_overlay(const OverlayGateInput& in, const OverlayGateConfig& config);

}  // namespace lapnav::core
