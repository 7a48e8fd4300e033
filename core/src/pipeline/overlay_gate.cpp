#include "lapnav/core/pipeline/overlay_gate.hpp"

#include <algorithm>
#include <limits>

namespace lapnav::core {

std::string_view describe(HideReason r) {
  switch (r) {
    case HideReason::none: return "overlay shown";
    case HideReason::no_calibration: return "calibration missing";
    case HideReason::tracker_link_down: return "tracker link lost: reconnecting";
    case HideReason::no_tracker_data: return "no tracker data yet";
    case HideReason::tool_missing: return "laparoscope sensor not seen by the tracker";
    case HideReason::out_of_volume: return "laparoscope sensor outside the tracker's volume";
    case HideReason::frame_too_old: return "video frame older than the pose history";
    case HideReason::pose_stale: return "tracker pose too old";
    case HideReason::gate_rejected: return "tracker pose rejected by the filter (jump)";
    case HideReason::pose_unconfirmed: return "tracker pose not yet confirmed (the filter is restarting)";
    case HideReason::partially_out: return "laparoscope sensor partially outside the tracker's volume";
    case HideReason::high_rms: return "tracker reports a high RMS error (field distortion?)";
    case HideReason::no_video: return "no video";
    case HideReason::switched_off: return "overlay switched off (foot switch or button)";
  }
  return "?";
}

std::string_view name(HideReason r) {
  switch (r) {
    case HideReason::none: return "shown";
    case HideReason::no_calibration: return "no_calibration";
    case HideReason::tracker_link_down: return "tracker_link_down";
    case HideReason::no_tracker_data: return "no_tracker_data";
    case HideReason::tool_missing: return "tool_missing";
    case HideReason::out_of_volume: return "out_of_volume";
    case HideReason::frame_too_old: return "frame_too_old";
    case HideReason::pose_stale: return "pose_stale";
    case HideReason::gate_rejected: return "gate_rejected";
    case HideReason::pose_unconfirmed: return "pose_unconfirmed";
    case HideReason::partially_out: return "partially_out";
    case HideReason::high_rms: return "high_rms";
    case HideReason::no_video: return "no_video";
    case HideReason::switched_off: return "switched_off";
  }
  return "?";
}

OverlayDecision decide_overlay(const OverlayGateInput& in, const OverlayGateConfig& config) {
  OverlayDecision d;
  d.pose_age_ms = in.newest_measurement_ns
                      ? static_cast<double>(std::max<std::int64_t>(0, in.t_frame_ns - *in.newest_measurement_ns)) / 1e6
                      : std::numeric_limits<double>::quiet_NaN();
  auto hide = [&](HideReason r) {
    d.reason = r;
    return d;
  };
  if (!in.calibrated) return hide(HideReason::no_calibration);
  if (!in.link_up) return hide(HideReason::tracker_link_down);
  switch (in.pose.reason) {
    case NoPose::none: break;
    case NoPose::not_initialised: return hide(HideReason::no_tracker_data);
    case NoPose::tool_missing:
      return hide(in.pose.pose.flags & kPoseOutOfVolume ? HideReason::out_of_volume : HideReason::tool_missing);
    case NoPose::before_oldest: return hide(HideReason::frame_too_old);
    case NoPose::not_yet: return hide(HideReason::pose_stale);
  }
  if (!in.newest_measurement_ns || in.t_frame_ns - *in.newest_measurement_ns > config.max_pose_age_ns)
    return hide(HideReason::pose_stale);
  if (in.pose.pose.flags & kPoseRejected) return hide(HideReason::gate_rejected);
  if (in.pose.pose.flags & kPoseUnconfirmed) return hide(HideReason::pose_unconfirmed);
  if (in.pose.pose.flags & kPosePartial) return hide(HideReason::partially_out);
  if (in.newest_rms_mm && !(*in.newest_rms_mm <= config.max_rms_mm)) return hide(HideReason::high_rms);
  return d;
}

}  // namespace lapnav::core
