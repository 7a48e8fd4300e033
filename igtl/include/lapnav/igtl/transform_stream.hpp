#pragma once
// What an OpenIGTLink server sends a tracker client (igtl_tracker.hpp), read as it arrives: the
// named transforms' TRANSFORM messages and TDATA elements as tool samples, a STATUS that is not
// OK as a missing tool, everything else passed over. Each message's size is checked for its type
// before the library unpacks it, and its CRC-64 by the library. A message's time goes through the
// clock model against its arrival (docs/openigtlink.md "A tracker from a server").
#include <span>
#include <string>
#include <vector>

#include "lapnav/core/time/clock_alignment.hpp"
#include "lapnav/emtracker/tracker.hpp"

namespace lapnav::igtl {

// A transform's tool name: StylusToTracker -> Stylus.
std::string tool_name(std::string_view transform);

class TransformStream {
 public:
  explicit TransformStream(std::vector<std::string> transforms);
  void restart();  // a new connection: nothing held, a new clock model
  void add(std::span<const std::uint8_t> bytes, std::int64_t t_receive_ns);
  bool pending() const;  // a header's worth held: take() may have samples without more bytes
  // The samples of whole messages held, at most out.size(); the rest stay for the next call. An
  // error when the bytes are not OpenIGTLink: the stream cannot be followed after that.
  core::Result<std::size_t> take(std::span<core::ToolSample> out, emtracker::LinkCounters& counters);

 private:
  void message(std::span<const std::uint8_t> bytes, std::span<core::ToolSample> out, std::size_t& n,
               emtracker::LinkCounters& counters);
  void emit(std::string_view transform, const Eigen::Matrix4d* matrix, std::uint64_t stamp,
            std::span<core::ToolSample> out, std::size_t& n, emtracker::LinkCounters& counters);

  std::vector<std::string> transforms_;
  std::vector<std::uint8_t> input_;
  std::uint64_t skip_ = 0;        // bytes of a message passed over, still to come
  std::int64_t received_ns_ = 0;  // when the newest bytes came
  core::ClockAlignment alignment_;
  std::uint32_t frame_ = 0;
};

}  // namespace lapnav::igtl
