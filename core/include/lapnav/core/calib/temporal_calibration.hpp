#pragma once
// Temporal calibration: the offset between tracker time and video time, from a
// recording in which the laparoscope moves while the camera sees the fixed target. Both see
// one rigid motion, so their angular speeds |omega(t)| agree whatever the frames (the hand-eye
// rotation does not change a speed). The offset is the shift that best correlates the two
// speed signals (Pearson, on a 1 ms grid, refined by a parabola through the peak); its
// uncertainty is the spread of the same estimate over five consecutive segments.
//   offset: pose for a frame = tracker pose at (frame.t_capture + offset)   (docs/architecture.md)
#include <cstdint>
#include <optional>
#include <vector>

#include "lapnav/core/geometry/pose.hpp"

namespace lapnav::core::calib {

struct TimedPose {
  std::int64_t t_ns = 0;
  Pose pose;
};

struct TemporalOptions {
  double max_offset_ms = 250;    // searched within +- this
  double min_correlation = 0.6;  // a weaker peak is refused: too little or mismatched motion
  double min_speed_deg_s = 5;    // the motion's RMS angular speed must reach this
};

struct TemporalCalibration {
  double offset_ms = 0, sd_ms = 0;
  double correlation = 0;  // at the peak
  double overlap_s = 0;    // the time both recordings cover
};

// The pose at time t from a time-ordered series: linear in position, slerp in rotation between
// the two samples around t; nullopt outside the series or across a gap longer than max_gap_ns.
std::optional<Pose> pose_at(const std::vector<TimedPose>& series, std::int64_t t_ns, std::int64_t max_gap_ns);

// tracker: T_field_sensor over time; camera: T_camera_target over time (either may be at any
// rate; each must be in time order, with at least 20 poses).
Result<TemporalCalibration> calibrate_temporal(const std::vector<TimedPose>& tracker,
                                               const std::vector<TimedPose>& camera,
                                               const TemporalOptions& options = {});

}  // namespace lapnav::core::calib
