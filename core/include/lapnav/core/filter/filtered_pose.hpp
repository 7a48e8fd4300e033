#pragma once
// What the filter and the pose history hand to their consumers: a pose at a time with its
// uncertainty and flags, or the reason there is none. Plain values, no heap, no strings built
// on the real-time path (describe() returns a literal).
#include <cstdint>
#include <string_view>

#include "lapnav/core/geometry/pose.hpp"

namespace lapnav::core {

// Bits of FilteredPose::flags. Any flag means "do not draw this without saying why".
enum PoseFlag : std::uint8_t {
  kPoseRejected = 1 << 0,       // the newest measurement failed the innovation gate
  kPosePartial = 1 << 1,        // the device said partially out of volume
  kPoseClockSuspect = 1 << 2,   // its timestamp disagreed with the device clock model
  kPoseReinitialised = 1 << 3,  // the filter restarted at this sample (gap or repeated rejections)
  kPoseOutOfVolume = 1 << 4,    // on a "tool missing" mark: the device said out of its volume
  kPoseUnconfirmed = 1 << 5,    // the filter (re)started and no later measurement has agreed yet
};

struct FilteredPose {
  std::int64_t t_ns = 0;  // CLOCK_MONOTONIC, the time the pose is for
  Pose T_field_sensor;
  Eigen::Vector3d velocity_mm_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_velocity_rad_s = Eigen::Vector3d::Zero();  // in the sensor frame
  double position_sigma_mm = 0;                                      // 1 sigma per axis
  double rotation_sigma_rad = 0;                                     // 1 sigma per axis, RMS over the three
  bool has_position = false;
  bool has_orientation = false;
  bool predicted = false;  // t_ns is past the newest measurement
  std::uint8_t flags = 0;
};

enum class NoPose : std::uint8_t {
  none,             // there is a pose
  not_initialised,  // no measurement yet
  before_oldest,    // t is older than anything kept
  not_yet,          // t is past the newest measurement by more than the horizon: the stream is late
  tool_missing,     // the device reported the tool missing (or out of volume) at or before t
};

constexpr std::string_view describe(NoPose r) {
  switch (r) {
    case NoPose::none: return "pose available";
    case NoPose::not_initialised: return "no measurement yet";
    case NoPose::before_oldest: return "older than the pose history";
    case NoPose::not_yet: return "no pose yet: tracker data is later than the prediction horizon";
    case NoPose::tool_missing: return "tool not seen by the tracker";
  }
  return "?";
}

// The pose a state implies at t by its own velocities (constant velocity and rate):
// p + v dt and q exp(w dt); flagged predicted when t is past the state.
FilteredPose extrapolate(const FilteredPose& s, std::int64_t t_ns);

struct PoseAnswer {
  FilteredPose pose;
  NoPose reason = NoPose::none;
  bool ok() const { return reason == NoPose::none; }
};

}  // namespace lapnav::core
