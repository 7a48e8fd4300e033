#pragma once
// One tracker sample through a tool's pose filter and into its pose history: what the unit's
// tracker thread and `lapnav filter` both do with every sample (docs/architecture.md "The
// real-time loop"). Split in two so that the loop can filter outside the lock it shares with
// the render thread and hold the lock only for the history's push.
//   a filter state (accepted, started, or gated: the prediction, flagged)  -> push(state, step)
//   no pose in the sample (missing, out of volume)  -> push_missing, flagged out of volume when so
//   out of order, duplicate, invalid  -> nothing: the history keeps what it had
#include <cstdint>

#include "lapnav/core/filter/pose_filter.hpp"
#include "lapnav/core/time/pose_history.hpp"

namespace lapnav::core {

struct TrackingUpdate {
  UpdateOutcome outcome = UpdateOutcome::invalid;
  bool has_state = false;  // the filter has a state for this sample: state and step are set
  FilteredPose state;
  FilterStep step;
  std::int64_t t_ns = 0;           // the sample's measurement time
  std::uint8_t missing_flags = 0;  // for a sample without a pose: why (kPoseOutOfVolume)
};

TrackingUpdate filter_sample(PoseFilter& filter, const ToolSample& sample);

// True when the history took something (a state, or a time without a pose).
bool record(PoseHistory& history, const TrackingUpdate& update);

}  // namespace lapnav::core
