#include "lapnav/core/geometry/frame_graph.hpp"

#include <algorithm>

namespace lapnav::core {

Result<FrameId> FrameGraph::frame(std::string_view name) {
  if (auto id = find(name)) return *id;
  if (name.empty()) return invalid("frame name is empty");
  if (names_.size() >= kMaxFrames) return invalid("frame graph is full (32 frames)");
  names_.emplace_back(name);
  return static_cast<FrameId>(names_.size() - 1);
}

std::optional<FrameId> FrameGraph::find(std::string_view name) const {
  const auto it = std::find(names_.begin(), names_.end(), name);
  if (it == names_.end()) return std::nullopt;
  return static_cast<FrameId>(it - names_.begin());
}

FrameGraph::Edge* FrameGraph::find_edge(FrameId x, FrameId y) {
  for (Edge& e : edges_)
    if ((e.a == x && e.b == y) || (e.a == y && e.b == x)) return &e;
  return nullptr;
}

Status FrameGraph::set(FrameId to, FrameId from, const Pose& T, std::int64_t stamp_ns, std::string_view source) {
  if (to >= names_.size() || from >= names_.size() || to == from)
    return invalid("frame graph: an edge needs two different known frames");
  if (!T.is_finite()) {
    std::string msg = "frame graph: transform ";
    msg += names_[to];
    msg += " <- ";
    msg += names_[from];
    msg += " from ";
    msg += source;
    msg += " is not finite";
    return invalid(std::move(msg));
  }
  if (Edge* e = find_edge(to, from)) {
    e->a = to;
    e->b = from;
    e->T_a_b = T;
    e->stamp_ns = stamp_ns;
    if (e->source != source) e->source.assign(source);
    return {};
  }
  std::array<FrameId, kMaxFrames> p{};
  if (path(to, from, p) > 0) {
    std::string msg = "frame graph: ";
    msg += names_[to];
    msg += " and ";
    msg += names_[from];
    msg += " are already connected; a second path could disagree";
    return invalid(std::move(msg));
  }
  edges_.push_back({to, from, T, stamp_ns, std::string(source)});
  return {};
}

int FrameGraph::path(FrameId to, FrameId from, std::array<FrameId, kMaxFrames>& out) const {
  // Breadth-first from `from`; the forest has at most kMaxFrames nodes.
  std::array<int, kMaxFrames> parent;
  parent.fill(-1);
  std::array<FrameId, kMaxFrames> queue{};
  std::size_t head = 0, tail = 0;
  queue[tail++] = from;
  parent[from] = from;
  while (head < tail && parent[to] < 0) {
    const FrameId x = queue[head++];
    for (const Edge& e : edges_) {
      const int y = e.a == x ? e.b : e.b == x ? e.a : -1;
      if (y >= 0 && parent[y] < 0) {
        parent[y] = x;
        queue[tail++] = static_cast<FrameId>(y);
      }
    }
  }
  if (parent[to] < 0) return 0;
  int n = 0;
  for (int x = to; x != from; x = parent[x]) out[n++] = static_cast<FrameId>(x);
  out[n++] = from;
  std::reverse(out.begin(), out.begin() + n);  // from ... to
  return n;
}

Result<FrameGraph::Lookup> FrameGraph::lookup(FrameId to, FrameId from) const {
  if (to >= names_.size() || from >= names_.size()) return invalid("frame graph: unknown frame id");
  Lookup out;
  if (to == from) return out;
  std::array<FrameId, kMaxFrames> p{};
  const int n = path(to, from, p);
  if (n == 0) {
    std::string msg = "no transform known between ";
    msg += names_[from];
    msg += " and ";
    msg += names_[to];
    return invalid(std::move(msg));
  }
  for (int i = 1; i < n; ++i) {  // T_{p[i]}_from = T_{p[i]}_{p[i-1]} * T_{p[i-1]}_from
    const FrameId lo = p[i - 1], hi = p[i];
    for (const Edge& e : edges_) {
      if (!((e.a == hi && e.b == lo) || (e.a == lo && e.b == hi))) continue;
      out.transform = (e.a == hi ? e.T_a_b : e.T_a_b.inverse()) * out.transform;
      if (e.stamp_ns < out.oldest_stamp_ns) {
        out.oldest_stamp_ns = e.stamp_ns;
        out.oldest_source = e.source;
      }
      ++out.edges;
      break;
    }
  }
  return out;
}

}  // namespace lapnav::core
