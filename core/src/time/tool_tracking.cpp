#include "lapnav/core/time/tool_tracking.hpp"

namespace lapnav::core {

TrackingUpdate filter_sample(PoseFilter& filter, const ToolSample& sample) {
  TrackingUpdate u;
  u.outcome = filter.update(sample);
  u.t_ns = sample.t_sample_ns;
  u.has_state = u.outcome == UpdateOutcome::accepted || u.outcome == UpdateOutcome::initialised ||
                u.outcome == UpdateOutcome::rejected_gate;
  if (u.has_state) {
    u.state = filter.state();
    u.step = filter.step();
  }
  if (sample.status == ToolStatus::out_of_volume) u.missing_flags = kPoseOutOfVolume;
  return u;
}

bool record(PoseHistory& history, const TrackingUpdate& update) {
  if (update.has_state) return history.push(update.state, &update.step);
  if (update.outcome == UpdateOutcome::no_pose) return history.push_missing(update.t_ns, update.missing_flags);
  return false;
}

}  // namespace lapnav::core
