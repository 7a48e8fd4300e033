#pragma once
// The translation between lapnav's capture interface (V4L2 four-character codes, frame rates,
// one contiguous image per frame) and libcamera's (DRM pixel formats, frame durations in µs,
// dmabuf planes): pure functions, so what can be tested without a camera is tested.
#include <libcamera/camera.h>
#include <libcamera/framebuffer.h>
#include <libcamera/pixel_format.h>
#include <libcamera/stream.h>

#include <optional>
#include <utility>

#include "lapnav/camera/frame_source.hpp"

namespace lapnav::camera {

// V4L2 codes name bytes in memory order; DRM codes name a little-endian word from its most
// significant end. So V4L2's RGB24 (R, G, B in memory) is libcamera's BGR888, and BGR24 is
// RGB888. nullopt for a format lapnav does not take.
std::optional<libcamera::PixelFormat> libcamera_format(std::uint32_t v4l2_fourcc);
std::optional<std::uint32_t> v4l2_code(const libcamera::PixelFormat& format);

// The frame duration to ask for at `fps`, clamped to the camera's FrameDurationLimits
// (min, max) in µs where it reports them.
std::int64_t frame_duration_us(double fps, std::optional<std::pair<std::int64_t, std::int64_t>> limits_us);

// Fills a stream configuration from the request; an untranslatable format is refused.
core::Status apply_request(const CaptureRequest& request, libcamera::StreamConfiguration& stream);

// What the camera will deliver after validate(): format, size, stride, buffers and the rate
// the frame duration gives, with the adjustment described as V4L2's path describes it.
// A configuration validate() called Invalid, or a format lapnav cannot read, is refused.
core::Result<Negotiated> negotiated_from(const CaptureRequest& request, const libcamera::StreamConfiguration& stream,
                                         libcamera::CameraConfiguration::Status status, std::int64_t frame_duration_us);

// One frame buffer's memory, mapped for reading: the planes must lie one after another in
// one dmabuf (lapnav's Frame is one contiguous image); otherwise it is refused by name.
class MappedFrameBuffer {
 public:
  static core::Result<MappedFrameBuffer> map(const libcamera::FrameBuffer& buffer);
  MappedFrameBuffer(MappedFrameBuffer&& other) noexcept { *this = std::move(other); }
  MappedFrameBuffer& operator=(MappedFrameBuffer&& other) noexcept;
  ~MappedFrameBuffer();
  // The image: from the first plane's start, up to the end of the last plane.
  std::span<const std::uint8_t> image() const;

 private:
  MappedFrameBuffer() = default;
  void* base_ = nullptr;
  std::size_t length_ = 0, first_offset_ = 0;
};

// A completed request, in the terms lapnav needs from it.
struct Completion {
  std::uint32_t buffer_index = 0;
  std::uint32_t sequence = 0;                       // FrameMetadata::sequence
  std::uint64_t buffer_timestamp_ns = 0;            // FrameMetadata::timestamp
  std::optional<std::int64_t> sensor_timestamp_ns;  // controls::SensorTimestamp, when reported
  std::size_t bytes_used = 0;                       // over all planes
  std::int64_t t_dequeued_ns = 0;
};

// The completion as lapnav's Frame. The capture time is SensorTimestamp (the start of the
// first row's exposure) where the pipeline reports it, else the buffer's timestamp.
// libcamera documents both against CLOCK_BOOTTIME, which differs from CLOCK_MONOTONIC only
// by time spent suspended; the unit never suspends. (Untested on hardware.)
// A frame that claims more bytes than its buffer holds is refused.
core::Result<Frame> frame_from_completion(const Negotiated& n, const Completion& c, const MappedFrameBuffer& memory);

}  // namespace lapnav::camera
