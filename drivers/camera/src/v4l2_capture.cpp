#include "lapnav/camera/v4l2_capture.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>

namespace lapnav::camera {
namespace {

constexpr int kCapture = V4L2_BUF_TYPE_VIDEO_CAPTURE;

FieldOrder field_order(std::uint32_t f) {
  switch (f) {
    case V4L2_FIELD_NONE: return FieldOrder::progressive;
    case V4L2_FIELD_INTERLACED: return FieldOrder::interlaced;
    case V4L2_FIELD_INTERLACED_TB: return FieldOrder::top_first;
    case V4L2_FIELD_INTERLACED_BT: return FieldOrder::bottom_first;
    default: return FieldOrder::other;
  }
}

}  // namespace

core::Error V4l2Capture::failure(const char* call, std::error_code err) const {
  std::string m = path_ + ": " + call + " failed: " + std::strerror(err.value());
  core::ErrorKind kind = core::ErrorKind::protocol;
  if (err == std::errc::no_such_device || err == std::errc::io_error || err == std::errc::no_such_device_or_address) {
    kind = core::ErrorKind::port_io;
    m = path_ + ": the video device is gone (" + call + ": " + std::strerror(err.value()) +
        "): unplugged or powered off";
  }
  return {kind, std::move(m)};
}

core::Result<DeviceInfo> V4l2Capture::open() {
  close();
  if (const auto r = dev_.open(path_.c_str())) {
    const bool absent = r == std::errc::no_such_file_or_directory, denied = r == std::errc::permission_denied;
    const core::ErrorKind kind = absent                                    ? core::ErrorKind::port_not_found
                                 : denied                                  ? core::ErrorKind::port_permission
                                 : r == std::errc::device_or_resource_busy ? core::ErrorKind::port_busy
                                                                           : core::ErrorKind::port_io;
    const char* hint = absent ? " (no such video device)" : denied ? " (add the user to the video group)" : "";
    return core::Error{kind, "cannot open " + path_ + ": " + std::strerror(r.value()) + hint};
  }
  v4l2_capability cap{};
  if (const auto r = dev_.ioctl(VIDIOC_QUERYCAP, &cap)) {
    dev_.close();
    if (r == std::errc::inappropriate_io_control_operation)
      return core::Error{core::ErrorKind::unsupported, path_ + " is not a V4L2 device"};
    return failure("VIDIOC_QUERYCAP", r);
  }
  const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
    dev_.close();
    return core::Error{core::ErrorKind::unsupported,
                       path_ + " (" + reinterpret_cast<const char*>(cap.card) +
                           ") is not a streaming capture device (it may be the metadata node of a camera)"};
  }
  DeviceInfo info{reinterpret_cast<const char*>(cap.driver),
                  reinterpret_cast<const char*>(cap.card),
                  reinterpret_cast<const char*>(cap.bus_info),
                  {}};
  for (v4l2_fmtdesc d{.index = 0, .type = kCapture}; !dev_.ioctl(VIDIOC_ENUM_FMT, &d);
       d = v4l2_fmtdesc{.index = d.index + 1, .type = kCapture}) {
    for (v4l2_frmsizeenum s{.index = 0, .pixel_format = d.pixelformat};
         !dev_.ioctl(VIDIOC_ENUM_FRAMESIZES, &s) && s.type == V4L2_FRMSIZE_TYPE_DISCRETE;
         s = v4l2_frmsizeenum{.index = s.index + 1, .pixel_format = d.pixelformat}) {
      DeviceMode m{d.pixelformat, s.discrete.width, s.discrete.height, {}};
      for (v4l2_frmivalenum f{.index = 0, .pixel_format = d.pixelformat, .width = m.width, .height = m.height};
           !dev_.ioctl(VIDIOC_ENUM_FRAMEINTERVALS, &f) && f.type == V4L2_FRMIVAL_TYPE_DISCRETE; ++f.index)
        m.fps.push_back(static_cast<double>(f.discrete.denominator) / f.discrete.numerator);
      info.modes.push_back(std::move(m));
    }
  }
  return info;
}

core::Result<Negotiated> V4l2Capture::configure(const CaptureRequest& req) {
  v4l2_format f{};
  f.type = kCapture;
  f.fmt.pix.pixelformat = req.fourcc;
  f.fmt.pix.width = req.width;
  f.fmt.pix.height = req.height;
  f.fmt.pix.field = V4L2_FIELD_ANY;
  if (const auto r = dev_.ioctl(VIDIOC_S_FMT, &f)) return failure("VIDIOC_S_FMT", r);
  v4l2_streamparm p{};
  p.type = kCapture;
  p.parm.capture.timeperframe = {1000, static_cast<std::uint32_t>(std::lround(req.fps * 1000))};
  if (const auto r = dev_.ioctl(VIDIOC_S_PARM, &p)) return failure("VIDIOC_S_PARM", r);
  Negotiated n;
  n.fourcc = f.fmt.pix.pixelformat;
  n.width = f.fmt.pix.width;
  n.height = f.fmt.pix.height;
  n.bytesperline = f.fmt.pix.bytesperline;
  n.sizeimage = f.fmt.pix.sizeimage;
  n.field = field_order(f.fmt.pix.field);
  const v4l2_fract t = p.parm.capture.timeperframe;
  n.fps = t.numerator ? static_cast<double>(t.denominator) / t.numerator : req.fps;
  n.adjusted = describe_adjustment(req, n);

  v4l2_requestbuffers rb{};
  rb.count = req.buffers;
  rb.type = kCapture;
  rb.memory = V4L2_MEMORY_MMAP;
  if (const auto r = dev_.ioctl(VIDIOC_REQBUFS, &rb)) return failure("VIDIOC_REQBUFS", r);
  if (rb.count < 2)
    return core::Error{core::ErrorKind::unsupported, path_ + ": the device granted fewer than 2 buffers"};
  n.buffers = rb.count;
  maps_.assign(rb.count, {});
  for (std::uint32_t i = 0; i < rb.count; ++i) {
    v4l2_buffer b{};
    b.index = i;
    b.type = kCapture;
    b.memory = V4L2_MEMORY_MMAP;
    if (const auto r = dev_.ioctl(VIDIOC_QUERYBUF, &b)) return failure("VIDIOC_QUERYBUF", r);
    maps_[i] = {dev_.mmap(b.length, b.m.offset), b.length};
    if (!maps_[i].data)
      return core::Error{core::ErrorKind::port_io, path_ + ": cannot map buffer " + std::to_string(i)};
    if (const auto r = dev_.ioctl(VIDIOC_QBUF, &b)) return failure("VIDIOC_QBUF", r);
  }
  const int type = kCapture;
  if (const auto r = dev_.ioctl(VIDIOC_STREAMON, const_cast<int*>(&type))) return failure("VIDIOC_STREAMON", r);
  streaming_ = true;
  gaps_.restart();
  negotiated_ = n;
  return n;
}

core::Result<Frame> V4l2Capture::next(int timeout_ms) {
  if (!streaming_) return core::invalid(path_ + ": not streaming");
  const std::error_code p = dev_.poll(timeout_ms);
  if (p == std::errc::timed_out) {
    counters_.timeouts += timeout_ms > 0;
    return core::Error{core::ErrorKind::timeout, path_ + ": no frame within " + std::to_string(timeout_ms) + " ms"};
  }
  if (p) return failure("poll", p);
  v4l2_buffer b{};
  b.type = kCapture;
  b.memory = V4L2_MEMORY_MMAP;
  if (const auto r = dev_.ioctl(VIDIOC_DQBUF, &b)) {
    if (r == std::errc::resource_unavailable_try_again) {
      ++counters_.timeouts;
      return core::Error{core::ErrorKind::timeout, path_ + ": poll said ready but DQBUF had nothing"};
    }
    return failure("VIDIOC_DQBUF", r);
  }
  // A driver's word on which buffer and how many bytes is checked before the frame points
  // into memory: a bad index or an overlong bytesused would read outside the mappings.
  if (b.index >= maps_.size() || b.bytesused > maps_[b.index].length) {
    const std::string what =
        b.index >= maps_.size()
            ? "buffer " + std::to_string(b.index) + " of " + std::to_string(maps_.size())
            : std::to_string(b.bytesused) + " bytes in a buffer of " + std::to_string(maps_[b.index].length);
    if (b.index < maps_.size()) (void)dev_.ioctl(VIDIOC_QBUF, &b);  // give it back; the frame is lost
    ++counters_.dropped;
    return core::Error{core::ErrorKind::protocol, path_ + ": the device dequeued " + what};
  }
  Frame fr;
  fr.t_dequeued_ns = clock_.now_ns();
  fr.t_capture_ns = static_cast<std::int64_t>(b.timestamp.tv_sec) * hal::kNsPerS +
                    static_cast<std::int64_t>(b.timestamp.tv_usec) * 1000;
  if ((b.flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK) == V4L2_BUF_FLAG_TSTAMP_SRC_EOF)
    fr.t_capture_ns -= std::llround(1e9 / negotiated_.fps);  // stamped at the end: back to the start
  fr.sequence = b.sequence;
  fr.buffer = b.index;
  fr.fourcc = negotiated_.fourcc;
  fr.width = negotiated_.width;
  fr.height = negotiated_.height;
  fr.bytesperline = negotiated_.bytesperline;
  fr.field = field_order(b.field);
  fr.data = {static_cast<const std::uint8_t*>(maps_[b.index].data), b.bytesused};
  counters_.dropped += gaps_.lost_before(b.sequence);
  ++counters_.frames;
  return fr;
}

core::Status V4l2Capture::release(const Frame& fr) {
  v4l2_buffer b{};
  b.index = fr.buffer;
  b.type = kCapture;
  b.memory = V4L2_MEMORY_MMAP;
  if (const auto r = dev_.ioctl(VIDIOC_QBUF, &b)) return failure("VIDIOC_QBUF", r);
  return {};
}

void V4l2Capture::unmap_all() {
  for (const Mapping& m : maps_)
    if (m.data) (void)dev_.munmap(m.data, m.length);
  maps_.clear();
}

void V4l2Capture::close() {
  if (!dev_.is_open()) {
    unmap_all();
    return;
  }
  if (streaming_) {
    const int type = kCapture;
    (void)dev_.ioctl(VIDIOC_STREAMOFF, const_cast<int*>(&type));
  }
  streaming_ = false;
  unmap_all();
  v4l2_requestbuffers rb{};
  rb.type = kCapture;
  rb.memory = V4L2_MEMORY_MMAP;
  (void)dev_.ioctl(VIDIOC_REQBUFS, &rb);  // count 0: free them
  dev_.close();
}

}  // namespace lapnav::camera
