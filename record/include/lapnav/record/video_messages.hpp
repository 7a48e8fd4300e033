#pragma once
// Video frames as ROS 2 messages in CDR (docs/recording.md "Streams"), so that Foxglove shows
// them: raw formats as sensor_msgs/msg/Image, MJPEG as sensor_msgs/msg/CompressedImage. The
// header's stamp is the frame's capture time, the MCAP message's log time too; its publish
// time is when the driver handed the frame over, its sequence the device's frame counter.
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "lapnav/camera/frame.hpp"
#include "lapnav/camera/frame_source.hpp"
#include "lapnav/core/result.hpp"
#include "lapnav/io/mcap.hpp"
#include "lapnav/record/session_recorder.hpp"

namespace lapnav::record {

inline constexpr const char* kImageTopic = "/camera/image";
inline constexpr const char* kCompressedImageTopic = "/camera/image/compressed";
inline constexpr const char* kCameraFrameId = "camera";

// Whether a topic is the video's, raw or compressed.
inline bool is_video_topic(std::string_view topic) { return topic == kImageTopic || topic == kCompressedImageTopic; }

const Schema& image_schema();
const Schema& compressed_image_schema();

// The channel for the video the device negotiated: its topic and schema by format, and as the
// channel's metadata the format, size and rate (a compressed frame's size is not in its message).
SessionRecorder::ChannelId video_channel(SessionRecorder& recorder, const camera::Negotiated& mode);

// The message for `frame`: its size, and the message written into exactly that many bytes.
std::size_t video_message_size(const camera::Frame& frame);
void encode_video_message(const camera::Frame& frame, std::span<std::uint8_t> out);

// Queues `frame` on `channel` (made by video_channel); false when dropped.
bool record_frame(SessionRecorder& recorder, SessionRecorder::ChannelId channel, const camera::Frame& frame);

// The mode a channel made by video_channel names: format, width, height and rate; a channel
// whose metadata lacks one or holds what is not one is refused by name.
core::Result<camera::Negotiated> video_channel_mode(const io::McapChannel& channel);

// A recorded frame, its data a view into `message`; `buffer` is 0. Decodes a message of a
// channel (whose schema is named `schema_name`) that video_channel made.
core::Result<camera::Frame> decode_video_message(const std::string& schema_name, const io::McapChannel& channel,
                                                 const io::McapMessage& message);

}  // namespace lapnav::record
