#include "lapnav/record/video_messages.hpp"

#include <linux/videodev2.h>

#include <cstdio>

#include "cdr.hpp"

namespace lapnav::record {

namespace {

// How many frames the recorder's pool is filled with when a video channel opens.
constexpr std::size_t kReservedFrames = 16;

// ROS's names (sensor_msgs/image_encodings.hpp) for the formats the capture drivers give.
struct Encoding {
  std::uint32_t fourcc;
  const char* name;
};
constexpr Encoding kEncodings[] = {{V4L2_PIX_FMT_YUYV, "yuv422_yuy2"}, {V4L2_PIX_FMT_UYVY, "uyvy"},
                                   {V4L2_PIX_FMT_RGB24, "rgb8"},       {V4L2_PIX_FMT_BGR24, "bgr8"},
                                   {V4L2_PIX_FMT_NV12, "nv12"},        {V4L2_PIX_FMT_GREY, "mono8"}};

std::string ros_encoding(std::uint32_t fourcc) {
  for (const auto& e : kEncodings)
    if (e.fourcc == fourcc) return e.name;
  return camera::fourcc_name(fourcc);
}

std::uint32_t fourcc_of(const std::string& encoding) {
  for (const auto& e : kEncodings)
    if (encoding == e.name) return e.fourcc;
  return camera::fourcc_from_name(encoding);
}

bool compressed(std::uint32_t fourcc) { return fourcc == V4L2_PIX_FMT_MJPEG || fourcc == V4L2_PIX_FMT_JPEG; }

// The message for `f`, its data `data_bytes` long (counted only, when `w` counts).
void encode(const camera::Frame& f, std::size_t data_bytes, cdr::Writer& w) {
  w.stamp(f.t_capture_ns);
  w.str(kCameraFrameId);
  if (compressed(f.fourcc)) {
    w.str("jpeg");
  } else {
    w.u32(f.height);
    w.u32(f.width);
    w.str(ros_encoding(f.fourcc));
    w.u8(0);  // little-endian
    w.u32(f.bytesperline);
  }
  w.bytes(f.data.data(), data_bytes);
}

}  // namespace

const Schema& image_schema() {
  static const Schema s{"sensor_msgs/msg/Image", "ros2msg",
                        std::string("std_msgs/Header header\n"
                                    "uint32 height\n"
                                    "uint32 width\n"
                                    "string encoding\n"
                                    "uint8 is_bigendian\n"
                                    "uint32 step\n"
                                    "uint8[] data\n") +
                            cdr::kHeaderDefinitions};
  return s;
}

const Schema& compressed_image_schema() {
  static const Schema s{"sensor_msgs/msg/CompressedImage", "ros2msg",
                        std::string("std_msgs/Header header\n"
                                    "string format\n"
                                    "uint8[] data\n") +
                            cdr::kHeaderDefinitions};
  return s;
}

SessionRecorder::ChannelId video_channel(SessionRecorder& recorder, const camera::Negotiated& mode) {
  const bool jpeg = compressed(mode.fourcc);
  // Buffers for the frames that may wait while the writer syncs.
  cdr::Writer largest;
  encode({.fourcc = mode.fourcc, .width = mode.width, .height = mode.height, .bytesperline = mode.bytesperline},
         mode.sizeimage, largest);
  recorder.reserve(largest.size(), kReservedFrames);
  char fps[32];
  std::snprintf(fps, sizeof fps, "%g", mode.fps);
  return recorder.channel(jpeg ? kCompressedImageTopic : kImageTopic, jpeg ? compressed_image_schema() : image_schema(),
                          "cdr",
                          {{"format", camera::fourcc_name(mode.fourcc)},
                           {"width", std::to_string(mode.width)},
                           {"height", std::to_string(mode.height)},
                           {"fps", fps}});
}

std::size_t video_message_size(const camera::Frame& frame) {
  cdr::Writer w;
  encode(frame, frame.data.size(), w);
  return w.size();
}

void encode_video_message(const camera::Frame& frame, std::span<std::uint8_t> out) {
  cdr::Writer w(out);
  encode(frame, frame.data.size(), w);
}

bool record_frame(SessionRecorder& recorder, SessionRecorder::ChannelId channel, const camera::Frame& frame) {
  return recorder.record_with(channel, frame.sequence, frame.t_capture_ns, frame.t_dequeued_ns,
                              video_message_size(frame),
                              [&](std::span<std::uint8_t> out) { encode_video_message(frame, out); });
}

namespace {

std::uint32_t metadata_u32(const io::McapChannel& channel, const std::string& key) {
  auto it = channel.metadata.find(key);
  if (it == channel.metadata.end()) return 0;
  unsigned long v = 0;
  char extra = 0;
  return std::sscanf(it->second.c_str(), "%lu%c", &v, &extra) == 1 && v <= 65535 ? static_cast<std::uint32_t>(v) : 0;
}

}  // namespace

core::Result<camera::Negotiated> video_channel_mode(const io::McapChannel& channel) {
  camera::Negotiated n;
  const auto format = channel.metadata.find("format");
  n.fourcc = format == channel.metadata.end() ? 0 : camera::fourcc_from_name(format->second);
  n.width = metadata_u32(channel, "width");
  n.height = metadata_u32(channel, "height");
  const auto fps = channel.metadata.find("fps");
  char extra = 0;
  if (fps == channel.metadata.end() || std::sscanf(fps->second.c_str(), "%lf%c", &n.fps, &extra) != 1 ||
      !(n.fps >= 1 && n.fps <= 1000))
    n.fps = 0;
  if (n.fourcc == 0 || n.width == 0 || n.height == 0 || n.fps == 0)
    return core::invalid(channel.topic, "the channel does not name the video's format, width, height and rate");
  return n;
}

core::Result<camera::Frame> decode_video_message(const std::string& schema_name, const io::McapChannel& channel,
                                                 const io::McapMessage& message) {
  cdr::Reader r(message.data);
  camera::Frame f;
  const std::int64_t t_capture_ns = r.stamp();
  r.str();
  if (schema_name == compressed_image_schema().name) {
    if (r.str() != "jpeg") return core::invalid(channel.topic, "a compressed image whose format is not jpeg");
    f.fourcc = V4L2_PIX_FMT_MJPEG;
    f.width = metadata_u32(channel, "width");
    f.height = metadata_u32(channel, "height");
    if (f.width == 0 || f.height == 0) return core::invalid(channel.topic, "the channel names no width and height");
  } else if (schema_name == image_schema().name) {
    f.height = r.u32();
    f.width = r.u32();
    f.fourcc = fourcc_of(r.str());
    r.u8();
    f.bytesperline = r.u32();
  } else {
    return core::invalid(channel.topic, "its schema is " + schema_name + ", not an image");
  }
  f.data = r.bytes();
  if (!r.ok())
    return core::invalid(channel.topic, "message " + std::to_string(message.sequence) + " is cut short or malformed");
  f.t_capture_ns = t_capture_ns;
  f.t_dequeued_ns = static_cast<std::int64_t>(message.publish_time);
  f.sequence = message.sequence;
  return f;
}

}  // namespace lapnav::record
