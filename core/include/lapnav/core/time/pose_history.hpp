#pragma once
// The filtered states of one tool over the last seconds, answering "the pose at time t" for
// the render thread, which asks for the video frame's capture time (DESIGN.md "The real-time
// loop"). A preallocated ring: push() never allocates, the oldest state falls out.
//   oldest <= t <= newest: interpolated between the two states around t (cubic Hermite in
//     position with the filter's velocities, and in rotation with its angular velocities in
//     the tangent space at the earlier state); flags of both are kept.
//   newest < t <= newest + horizon: predicted with the newest state's velocities.
//   otherwise, or across a "tool missing" mark: no pose, with the reason.
// Single-threaded; the pipeline publishes it to the render thread.
#include <cstddef>
#include <vector>

#include "lapnav/core/filter/filtered_pose.hpp"

namespace lapnav::core {

class PoseHistory {
 public:
  PoseHistory(std::size_t capacity, std::int64_t horizon_ns);

  // States arrive in time order; one older than the newest is refused (false) and counted.
  bool push(const FilteredPose& state);
  // The tracker saw no pose of this tool at t (missing, out of volume: kPoseOutOfVolume). An
  // answer of tool_missing carries the mark's flags, so the reason is the one at t.
  bool push_missing(std::int64_t t_ns, std::uint8_t flags = 0);

  PoseAnswer at(std::int64_t t_ns) const;

  std::size_t size() const { return count_; }
  std::uint64_t refused() const { return refused_; }
  std::int64_t horizon_ns() const { return horizon_ns_; }

 private:
  const FilteredPose& item(std::size_t k) const { return ring_[(start_ + k) % ring_.size()]; }
  static bool is_missing(const FilteredPose& p) { return !p.has_position && !p.has_orientation; }

  std::vector<FilteredPose> ring_;
  std::size_t start_ = 0, count_ = 0;
  std::int64_t horizon_ns_;
  std::uint64_t refused_ = 0;
};

}  // namespace lapnav::core
