#pragma once
// A tracker's decoded samples in a recording (docs/recording.md "Streams"): each tool's samples
// on /tracker/TOOL as the JSON line `lapnav track --format jsonl` prints, the message's log
// time the sample time, its publish time the reply's arrival, its sequence the device's frame;
// and the poses as ROS 2 tf2_msgs/msg/TFMessage on /tf (metres, the field as parent), which
// Foxglove's 3D panel draws.
#include <array>
#include <string>

#include "lapnav/core/result.hpp"
#include "lapnav/core/tool_sample.hpp"
#include "lapnav/io/mcap.hpp"
#include "lapnav/record/session_recorder.hpp"

namespace lapnav::record {

inline constexpr const char* kTransformTopic = "/tf";
inline constexpr const char* kFieldFrameId = "field";

const Schema& tool_sample_schema();
const Schema& tf_message_schema();

// A /tracker/TOOL message back to the sample it was (the times from the message).
core::Result<core::ToolSample> sample_from_message(const io::McapChannel& channel, const io::McapMessage& message);

// The tracker thread's side: finds or opens a tool's channel, then queues the sample and its
// transform. Opening a tool's channel allocates; a sample after that does not.
class TrackerRecording {
 public:
  explicit TrackerRecording(SessionRecorder& recorder);
  void sample(const core::ToolSample& s);

 private:
  static constexpr std::size_t kMaxTools = 16;
  struct Tool {
    std::array<char, 12> name{};
    SessionRecorder::ChannelId channel = 0;
  };
  SessionRecorder& recorder_;
  SessionRecorder::ChannelId tf_;
  std::array<Tool, kMaxTools> tools_{};
  std::size_t tool_count_ = 0;
  std::uint32_t tf_sequence_ = 0;
};

}  // namespace lapnav::record
