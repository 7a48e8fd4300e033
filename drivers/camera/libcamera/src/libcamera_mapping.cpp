#include "lapnav/camera/libcamera_mapping.hpp"

#include <sys/mman.h>
#include <sys/stat.h>

#include <libcamera/formats.h>
#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>

namespace lapnav::camera {
namespace {

struct FormatPair {
  std::uint32_t v4l2;
  libcamera::PixelFormat libcamera;
};

// libcamera's own table (src/libcamera/v4l2_pixelformat.cpp) pairs them the same way.
constexpr std::array<FormatPair, 6> kFormats{{
    {V4L2_PIX_FMT_YUYV, libcamera::formats::YUYV},
    {V4L2_PIX_FMT_UYVY, libcamera::formats::UYVY},
    {V4L2_PIX_FMT_NV12, libcamera::formats::NV12},
    {V4L2_PIX_FMT_RGB24, libcamera::formats::BGR888},
    {V4L2_PIX_FMT_BGR24, libcamera::formats::RGB888},
    {V4L2_PIX_FMT_MJPEG, libcamera::formats::MJPEG},
}};

bool same_file(int a, int b) {
  struct stat sa {
  }, sb{};
  return fstat(a, &sa) == 0 && fstat(b, &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

}  // namespace

std::optional<libcamera::PixelFormat> libcamera_format(std::uint32_t fourcc) {
  for (const auto& f : kFormats)
    if (f.v4l2 == fourcc) return f.libcamera;
  return std::nullopt;
}

std::optional<std::uint32_t> v4l2_code(const libcamera::PixelFormat& format) {
  for (const auto& f : kFormats)
    if (f.libcamera == format) return f.v4l2;
  return std::nullopt;
}

std::int64_t frame_duration_us(double fps, std::optional<std::pair<std::int64_t, std::int64_t>> limits) {
  const std::int64_t d = std::llround(1e6 / fps);
  return limits ? std::clamp(d, limits->first, limits->second) : d;
}

core::Status apply_request(const CaptureRequest& r, libcamera::StreamConfiguration& stream) {
  const auto format = libcamera_format(r.fourcc);
  if (!format)
    return core::Error{core::ErrorKind::unsupported, "libcamera: lapnav does not capture " + fourcc_name(r.fourcc) +
                                                         " (YUYV, UYVY, NV12, RGB3, BGR3 or MJPG)"};
  if (!(r.fps > 0) || !std::isfinite(r.fps)) return core::invalid("libcamera: the frame rate must be positive");
  stream.pixelFormat = *format;
  stream.size = {r.width, r.height};
  stream.bufferCount = r.buffers;
  return {};
}

core::Result<Negotiated> negotiated_from(const CaptureRequest& r, const libcamera::StreamConfiguration& stream,
                                         libcamera::CameraConfiguration::Status status, std::int64_t duration_us) {
  if (status == libcamera::CameraConfiguration::Invalid)
    return core::Error{core::ErrorKind::unsupported, "libcamera: the camera cannot deliver " + fourcc_name(r.fourcc) +
                                                         " " + std::to_string(r.width) + "x" +
                                                         std::to_string(r.height)};
  const auto fourcc = v4l2_code(stream.pixelFormat);
  if (!fourcc)
    return core::Error{core::ErrorKind::unsupported, "libcamera: the camera offers " + stream.pixelFormat.toString() +
                                                         " instead, which lapnav does not read"};
  if (duration_us <= 0)
    return core::Error{core::ErrorKind::protocol, "libcamera: the camera reports no frame duration"};
  Negotiated n;
  n.fourcc = *fourcc;
  n.width = stream.size.width;
  n.height = stream.size.height;
  n.bytesperline = stream.stride;
  n.sizeimage = stream.frameSize;
  n.buffers = stream.bufferCount;
  n.fps = 1e6 / static_cast<double>(duration_us);
  n.adjusted = describe_adjustment(r, n);
  return n;
}

core::Result<MappedFrameBuffer> MappedFrameBuffer::map(const libcamera::FrameBuffer& buffer) {
  const auto& planes = buffer.planes();
  if (planes.empty()) return core::Error{core::ErrorKind::protocol, "libcamera: a frame buffer without planes"};
  std::size_t end = 0;
  for (std::size_t k = 0; k < planes.size(); ++k) {
    const auto& p = planes[k];
    if (!p.fd.isValid())  // (libcamera itself asserts that every plane has an offset)
      return core::Error{core::ErrorKind::protocol, "libcamera: plane " + std::to_string(k) + " has no memory"};
    if (k > 0 && (!same_file(p.fd.get(), planes[0].fd.get()) || p.offset != end))
      return core::Error{core::ErrorKind::unsupported,
                         "libcamera: the camera's image planes lie apart in memory; lapnav takes one contiguous image"};
    end = static_cast<std::size_t>(p.offset) + p.length;
  }
  void* base = ::mmap(nullptr, end, PROT_READ, MAP_SHARED, planes[0].fd.get(), 0);
  if (base == MAP_FAILED)
    return core::Error{core::ErrorKind::port_io,
                       std::string("libcamera: cannot map a frame buffer: ") + std::strerror(errno)};
  MappedFrameBuffer m;
  m.base_ = base;
  m.length_ = end;
  m.first_offset_ = planes[0].offset;
  return m;
}

MappedFrameBuffer& MappedFrameBuffer::operator=(MappedFrameBuffer&& o) noexcept {
  std::swap(base_, o.base_);
  std::swap(length_, o.length_);
  std::swap(first_offset_, o.first_offset_);
  return *this;
}

MappedFrameBuffer::~MappedFrameBuffer() {
  if (base_) ::munmap(base_, length_);
}

std::span<const std::uint8_t> MappedFrameBuffer::image() const {
  if (!base_) return {};
  return {static_cast<const std::uint8_t*>(base_) + first_offset_, length_ - first_offset_};
}

core::Result<Frame> frame_from_completion(const Negotiated& n, const Completion& c, const MappedFrameBuffer& memory) {
  const auto image = memory.image();
  if (c.bytes_used > image.size())
    return core::Error{core::ErrorKind::protocol, "libcamera: frame " + std::to_string(c.sequence) + " claims " +
                                                      std::to_string(c.bytes_used) + " bytes in a buffer of " +
                                                      std::to_string(image.size())};
  Frame f;
  f.t_capture_ns = c.sensor_timestamp_ns ? *c.sensor_timestamp_ns : static_cast<std::int64_t>(c.buffer_timestamp_ns);
  f.t_dequeued_ns = c.t_dequeued_ns;
  f.sequence = c.sequence;
  f.buffer = c.buffer_index;
  f.fourcc = n.fourcc;
  f.width = n.width;
  f.height = n.height;
  f.bytesperline = n.bytesperline;
  f.field = FieldOrder::progressive;
  f.data = image.first(c.bytes_used);
  return f;
}

}  // namespace lapnav::camera
