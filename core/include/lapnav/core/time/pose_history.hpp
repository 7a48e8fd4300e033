#pragma once
// The filtered states of one tool over the last seconds, answering "the pose at time t" for
// the render thread, which asks for the video frame's capture time (docs/architecture.md "The real-time
// loop"). A preallocated ring: push() never allocates, the oldest state falls out.
//   oldest <= t <= newest: interpolated between the two states around t (cubic Hermite in
//     position with the filter's velocities, and in rotation with its angular velocities in
//     the tangent space at the earlier state); flags of both are kept.
//   newest < t <= newest + horizon: predicted with the newest state's velocities.
//   otherwise, or across a "tool missing" mark: no pose, with the reason.
// Given the filter's steps and smoothing_steps > 0, the two states around t are first smoothed
// (fixed_lag_smoother.hpp) with up to smoothing_steps later states of the same track: a frame
// drawn at its capture time is drawn with the samples that arrived after it, not only before.
// Single-threaded; the pipeline publishes it to the render thread.
#include <cstddef>
#include <vector>

#include "lapnav/core/filter/filtered_pose.hpp"
#include "lapnav/core/filter/fixed_lag_smoother.hpp"

namespace lapnav::core {

class PoseHistory {
 public:
  PoseHistory(std::size_t capacity, std::int64_t horizon_ns, int smoothing_steps = 0);

  // States arrive in time order; one older than the newest is refused (false) and counted.
  // `step`: the filter's step for this state (PoseFilter::step), for smoothing.
  bool push(const FilteredPose& state, const FilterStep* step = nullptr);
  // The tracker saw no pose of this tool at t (missing, out of volume: kPoseOutOfVolume). An
  // answer of tool_missing carries the mark's flags, so the reason is the one at t.
  bool push_missing(std::int64_t t_ns, std::uint8_t flags = 0);

  PoseAnswer at(std::int64_t t_ns) const;

  std::size_t size() const { return count_; }
  std::uint64_t refused() const { return refused_; }
  std::int64_t horizon_ns() const { return horizon_ns_; }

 private:
  const FilteredPose& item(std::size_t k) const { return ring_[(start_ + k) % ring_.size()]; }
  const FilterStep& step(std::size_t k) const { return steps_[(start_ + k) % ring_.size()]; }
  static bool is_missing(const FilteredPose& p) { return !p.has_position && !p.has_orientation; }
  // States k and k+1 smoothed with the later states of their track.
  void smooth(std::size_t k, FilteredPose& s0, FilteredPose& s1) const;

  std::vector<FilteredPose> ring_;
  std::vector<FilterStep> steps_;  // beside ring_, when smoothing
  int smoothing_steps_;
  std::size_t start_ = 0, count_ = 0;
  std::int64_t horizon_ns_;
  std::uint64_t refused_ = 0;
};

}  // namespace lapnav::core
