#pragma once
// Named coordinate frames and the transforms between them (field, sensor, camera, ct, ...).
// Each edge holds T_to_from, where it came from (a tracker tool, a calibration file) and, for
// measured edges, the time its data was taken. A lookup composes the path between two frames
// and reports the oldest measured edge on it, so a consumer can refuse a stale chain
// (docs/architecture.md "Safety rules"). The graph is a forest: an edge that would close a loop is refused,
// because two paths between the same frames could disagree.
// No allocation after the frames and edges exist: updating an edge copies into its slot.
#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "lapnav/core/geometry/pose.hpp"

namespace lapnav::core {

using FrameId = std::uint8_t;

class FrameGraph {
 public:
  static constexpr std::size_t kMaxFrames = 32;
  static constexpr std::int64_t kStatic = std::numeric_limits<std::int64_t>::max();

  // The id of a named frame, added if new.
  Result<FrameId> frame(std::string_view name);
  std::optional<FrameId> find(std::string_view name) const;
  std::string_view name(FrameId id) const { return names_.at(id); }

  // Sets T_to_from measured at stamp_ns (CLOCK_MONOTONIC ns), or a static one (a calibration).
  // Replaces an existing edge between the two frames, whichever way it was given.
  Status set(FrameId to, FrameId from, const Pose& T_to_from, std::int64_t stamp_ns, std::string_view source);
  Status set_static(FrameId to, FrameId from, const Pose& T_to_from, std::string_view source) {
    return set(to, from, T_to_from, kStatic, source);
  }

  struct Lookup {
    Pose transform;                          // T_to_from
    std::int64_t oldest_stamp_ns = kStatic;  // kStatic if every edge on the path is static
    std::string_view oldest_source;          // the edge that stamp belongs to
    int edges = 0;
  };
  Result<Lookup> lookup(FrameId to, FrameId from) const;

 private:
  struct Edge {
    FrameId a, b;  // T_a_b
    Pose T_a_b;
    std::int64_t stamp_ns;
    std::string source;
  };
  Edge* find_edge(FrameId x, FrameId y);
  // Frames on the path from `from` to `to` (both included), in order; empty if unconnected.
  int path(FrameId to, FrameId from, std::array<FrameId, kMaxFrames>& out) const;

  std::vector<std::string> names_;
  std::vector<Edge> edges_;
};

}  // namespace lapnav::core
