#include "lapnav/sim/sim_capture_card.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "lapnav/sim/trajectory.hpp"

namespace lapnav::sim {
namespace {

constexpr std::int64_t kPage = 4096;
constexpr std::uint64_t kJitterStream = 0x5643;  // keeps these draws apart from the others'

void copy_name(__u8* dst, std::size_t n, const char* src) {
  std::memset(dst, 0, n);
  std::snprintf(reinterpret_cast<char*>(dst), n, "%s", src);
}

}  // namespace

bool pixel_layout(std::uint32_t fourcc, std::uint32_t w, std::uint32_t h, std::uint32_t& bpl, std::uint32_t& size) {
  switch (fourcc) {
    case V4L2_PIX_FMT_YUYV:
    case V4L2_PIX_FMT_UYVY: bpl = 2 * w, size = bpl * h; return true;
    case V4L2_PIX_FMT_NV12: bpl = w, size = w * h * 3 / 2; return true;
    case V4L2_PIX_FMT_RGB24:
    case V4L2_PIX_FMT_BGR24: bpl = 3 * w, size = bpl * h; return true;
    case V4L2_PIX_FMT_MJPEG: bpl = 0, size = 2 * w * h; return true;
    default: return false;
  }
}

SimCaptureCard::SimCaptureCard(const hal::Clock& clock, SimCaptureConfig config, FramePainter painter)
    : clock_(clock), cfg_(std::move(config)), painter_(std::move(painter)) {
  // Power-up format: the first format at the first mode.
  fmt_.width = cfg_.modes.front().width;
  fmt_.height = cfg_.modes.front().height;
  fmt_.pixelformat = cfg_.formats.front();
  fmt_.field = cfg_.modes.front().field;
  fmt_.colorspace = V4L2_COLORSPACE_SMPTE170M;
  pixel_layout(fmt_.pixelformat, fmt_.width, fmt_.height, fmt_.bytesperline, fmt_.sizeimage);
  fps_ = cfg_.modes.front().fps.front();
}

SimCaptureCard::~SimCaptureCard() = default;

std::uint32_t SimCaptureCard::frame_period_ns() const { return static_cast<std::uint32_t>(hal::kNsPerS / fps_); }

std::int64_t SimCaptureCard::frame_due_ns(std::uint32_t sequence) const {
  return stream_t0_ns_ + static_cast<std::int64_t>(sequence) * frame_period_ns();
}

std::error_code SimCaptureCard::open(const char*) {
  const std::int64_t now = clock_.now_ns();
  if (unplugged_) {
    if (open_ || now < unplugged_at_ns_ + static_cast<std::int64_t>(cfg_.replug_after_s * 1e9))
      return hal::errno_code(ENOENT);
    unplugged_ = false;  // plugged back in: a fresh device
    plugged_streamon_ns_ = -1;
  }
  if (open_) return hal::errno_code(EBUSY);
  open_ = true;
  return {};
}

void SimCaptureCard::close() {
  if (!open_) return;
  streaming_ = false;
  incoming_.clear();
  // Mapped buffers stay valid until munmap, as the kernel keeps them.
  std::erase_if(buffers_, [](const Buffer& b) { return b.mappings == 0; });
  if (buffers_.empty()) buffers_.shrink_to_fit();
  open_ = false;
}

BufferCensus SimCaptureCard::census() const {
  BufferCensus c;
  c.allocated = buffers_.size();
  for (const Buffer& b : buffers_) {
    c.mapped += static_cast<std::size_t>(b.mappings);
    c.with_card += b.queued || b.done ? 1 : 0;
  }
  return c;
}

const CaptureMode* SimCaptureCard::mode_for(std::uint32_t w, std::uint32_t h) const {
  for (const auto& m : cfg_.modes)
    if (m.width == w && m.height == h) return &m;
  return nullptr;
}

std::error_code SimCaptureCard::ioctl(unsigned long request, void* arg) {
  if (!open_) return hal::errno_code(EBADF);
  if (advance(clock_.now_ns())) return hal::errno_code(ENODEV);
  switch (request) {
    case VIDIOC_QUERYCAP: return query_cap(*static_cast<v4l2_capability*>(arg));
    case VIDIOC_ENUM_FMT: return enum_fmt(*static_cast<v4l2_fmtdesc*>(arg));
    case VIDIOC_ENUM_FRAMESIZES: return enum_sizes(*static_cast<v4l2_frmsizeenum*>(arg));
    case VIDIOC_ENUM_FRAMEINTERVALS: return enum_intervals(*static_cast<v4l2_frmivalenum*>(arg));
    case VIDIOC_G_FMT: {
      auto& f = *static_cast<v4l2_format*>(arg);
      if (f.type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return hal::errno_code(EINVAL);
      f.fmt.pix = fmt_;
      return {};
    }
    case VIDIOC_TRY_FMT: return try_fmt(*static_cast<v4l2_format*>(arg));
    case VIDIOC_S_FMT: return set_fmt(*static_cast<v4l2_format*>(arg));
    case VIDIOC_G_PARM: return parm(*static_cast<v4l2_streamparm*>(arg), false);
    case VIDIOC_S_PARM: return parm(*static_cast<v4l2_streamparm*>(arg), true);
    case VIDIOC_REQBUFS: return reqbufs(*static_cast<v4l2_requestbuffers*>(arg));
    case VIDIOC_QUERYBUF: return querybuf(*static_cast<v4l2_buffer*>(arg));
    case VIDIOC_QBUF: return qbuf(*static_cast<v4l2_buffer*>(arg));
    case VIDIOC_DQBUF: return dqbuf(*static_cast<v4l2_buffer*>(arg));
    case VIDIOC_STREAMON: return streamon(*static_cast<const int*>(arg));
    case VIDIOC_STREAMOFF: return streamoff(*static_cast<const int*>(arg));
    default: return hal::errno_code(ENOTTY);
  }
}

std::error_code SimCaptureCard::query_cap(v4l2_capability& cap) const {
  std::memset(&cap, 0, sizeof cap);
  copy_name(cap.driver, sizeof cap.driver, "lapnav-sim");
  copy_name(cap.card, sizeof cap.card, "lapnav simulated capture card");
  copy_name(cap.bus_info, sizeof cap.bus_info, "platform:lapnav-sim");
  cap.version = 0x060100;
  cap.device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
  cap.capabilities = cap.device_caps | V4L2_CAP_DEVICE_CAPS;
  return {};
}

std::error_code SimCaptureCard::enum_fmt(v4l2_fmtdesc& d) const {
  if (d.type != V4L2_BUF_TYPE_VIDEO_CAPTURE || d.index >= cfg_.formats.size()) return hal::errno_code(EINVAL);
  const std::uint32_t index = d.index, type = d.type;
  std::memset(&d, 0, sizeof d);
  d.index = index;
  d.type = type;
  d.pixelformat = cfg_.formats[index];
  char name[32];
  std::snprintf(name, sizeof name, "%.4s", reinterpret_cast<const char*>(&d.pixelformat));
  copy_name(d.description, sizeof d.description, name);
  return {};
}

std::error_code SimCaptureCard::enum_sizes(v4l2_frmsizeenum& s) const {
  if (std::find(cfg_.formats.begin(), cfg_.formats.end(), s.pixel_format) == cfg_.formats.end() ||
      s.index >= cfg_.modes.size())
    return hal::errno_code(EINVAL);
  s.type = V4L2_FRMSIZE_TYPE_DISCRETE;
  s.discrete = {cfg_.modes[s.index].width, cfg_.modes[s.index].height};
  return {};
}

std::error_code SimCaptureCard::enum_intervals(v4l2_frmivalenum& f) const {
  const CaptureMode* m = mode_for(f.width, f.height);
  if (!m || std::find(cfg_.formats.begin(), cfg_.formats.end(), f.pixel_format) == cfg_.formats.end() ||
      f.index >= m->fps.size())
    return hal::errno_code(EINVAL);
  f.type = V4L2_FRMIVAL_TYPE_DISCRETE;
  f.discrete = {1, static_cast<std::uint32_t>(m->fps[f.index])};
  return {};
}

std::error_code SimCaptureCard::try_fmt(v4l2_format& f) const {
  if (f.type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return hal::errno_code(EINVAL);
  v4l2_pix_format& p = f.fmt.pix;
  // A driver adjusts what it cannot do and says what it did, rather than refusing.
  if (std::find(cfg_.formats.begin(), cfg_.formats.end(), p.pixelformat) == cfg_.formats.end())
    p.pixelformat = cfg_.formats.front();
  const CaptureMode* best = &cfg_.modes.front();
  auto distance = [&](const CaptureMode& m) {
    return std::abs(static_cast<long>(m.width) - static_cast<long>(p.width)) +
           std::abs(static_cast<long>(m.height) - static_cast<long>(p.height));
  };
  for (const auto& m : cfg_.modes)
    if (distance(m) < distance(*best)) best = &m;
  p.width = best->width;
  p.height = best->height;
  p.field = best->field;
  p.colorspace = V4L2_COLORSPACE_SMPTE170M;
  pixel_layout(p.pixelformat, p.width, p.height, p.bytesperline, p.sizeimage);
  return {};
}

std::error_code SimCaptureCard::set_fmt(v4l2_format& f) {
  if (const auto r = try_fmt(f)) return r;
  if (!buffers_.empty()) return hal::errno_code(EBUSY);  // the buffers were sized for the old format
  fmt_ = f.fmt.pix;
  const CaptureMode* m = mode_for(fmt_.width, fmt_.height);
  if (std::find(m->fps.begin(), m->fps.end(), fps_) == m->fps.end()) fps_ = m->fps.front();
  return {};
}

std::error_code SimCaptureCard::parm(v4l2_streamparm& p, bool set) {
  if (p.type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return hal::errno_code(EINVAL);
  const CaptureMode* m = mode_for(fmt_.width, fmt_.height);
  if (set) {
    if (streaming_) return hal::errno_code(EBUSY);
    const v4l2_fract t = p.parm.capture.timeperframe;
    const double wanted = t.numerator == 0 ? m->fps.back() : static_cast<double>(t.denominator) / t.numerator;
    fps_ = *std::min_element(m->fps.begin(), m->fps.end(),
                             [&](int a, int b) { return std::abs(a - wanted) < std::abs(b - wanted); });
  }
  std::memset(&p.parm, 0, sizeof p.parm);
  p.parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
  p.parm.capture.timeperframe = {1, static_cast<std::uint32_t>(fps_)};
  return {};
}

std::error_code SimCaptureCard::reqbufs(v4l2_requestbuffers& r) {
  if (r.type != V4L2_BUF_TYPE_VIDEO_CAPTURE || r.memory != V4L2_MEMORY_MMAP) return hal::errno_code(EINVAL);
  if (streaming_) return hal::errno_code(EBUSY);
  for (const auto& b : buffers_)
    if (b.mappings > 0) return hal::errno_code(EBUSY);
  buffers_.clear();
  incoming_.clear();
  if (r.count == 0) return {};
  r.count = std::clamp<std::uint32_t>(r.count, 2, cfg_.max_buffers);
  const auto stride = (static_cast<std::int64_t>(fmt_.sizeimage) + kPage - 1) / kPage * kPage;
  buffers_.resize(r.count);
  for (std::uint32_t i = 0; i < r.count; ++i) {
    Buffer& b = buffers_[i];
    b.length = fmt_.sizeimage;
    b.data = std::make_unique<std::uint8_t[]>(b.length);
    b.offset = i * stride;
    b.info.index = i;
    b.info.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.info.memory = V4L2_MEMORY_MMAP;
    b.info.length = static_cast<std::uint32_t>(b.length);
    b.info.m.offset = static_cast<std::uint32_t>(b.offset);
    fill(b, 0, 0);  // primes the painter for this format, so the first frame costs no more than the rest
  }
  r.capabilities = V4L2_BUF_CAP_SUPPORTS_MMAP;
  return {};
}

std::error_code SimCaptureCard::querybuf(v4l2_buffer& b) const {
  if (b.type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b.index >= buffers_.size()) return hal::errno_code(EINVAL);
  const Buffer& buf = buffers_[b.index];
  b = buf.info;
  b.flags = (buf.info.flags & ~(V4L2_BUF_FLAG_QUEUED | V4L2_BUF_FLAG_DONE | V4L2_BUF_FLAG_MAPPED)) |
            (buf.queued ? V4L2_BUF_FLAG_QUEUED : 0) | (buf.done ? V4L2_BUF_FLAG_DONE : 0) |
            (buf.mappings > 0 ? V4L2_BUF_FLAG_MAPPED : 0);
  return {};
}

void* SimCaptureCard::mmap(std::size_t length, std::int64_t offset) {
  if (!open_ || unplugged_) return nullptr;
  for (Buffer& b : buffers_)
    if (b.offset == offset && length <= b.length && length > 0) {
      ++b.mappings;
      return b.data.get();
    }
  return nullptr;
}

std::error_code SimCaptureCard::munmap(void* addr, std::size_t) {
  for (auto it = buffers_.begin(); it != buffers_.end(); ++it)
    if (it->data.get() == addr && it->mappings > 0) {
      --it->mappings;
      if (!open_ && it->mappings == 0) buffers_.erase(it);  // freed with its last mapping
      return {};
    }
  return hal::errno_code(EINVAL);
}

std::error_code SimCaptureCard::qbuf(v4l2_buffer& b) {
  if (b.type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b.memory != V4L2_MEMORY_MMAP || b.index >= buffers_.size())
    return hal::errno_code(EINVAL);
  Buffer& buf = buffers_[b.index];
  if (buf.queued || buf.done) return hal::errno_code(EINVAL);  // already with the driver
  buf.queued = true;
  incoming_.push_back(b.index);
  b.flags = (b.flags & ~V4L2_BUF_FLAG_DONE) | V4L2_BUF_FLAG_QUEUED;
  return {};
}

std::error_code SimCaptureCard::dqbuf(v4l2_buffer& b) {
  if (b.type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b.memory != V4L2_MEMORY_MMAP) return hal::errno_code(EINVAL);
  if (!streaming_) return hal::errno_code(EINVAL);
  const std::int64_t now = clock_.now_ns();
  // The oldest filled buffer that has been delivered.
  Buffer* best = nullptr;
  for (Buffer& buf : buffers_)
    if (buf.done && buf.deliver_ns <= now && (!best || buf.info.sequence < best->info.sequence)) best = &buf;
  if (!best) return hal::errno_code(EAGAIN);
  paint(*best);  // a driver that dequeues without polling
  best->done = false;
  b = best->info;
  b.flags &= ~(V4L2_BUF_FLAG_QUEUED | V4L2_BUF_FLAG_DONE);
  b.flags |= best->mappings > 0 ? V4L2_BUF_FLAG_MAPPED : 0;
  return {};
}

std::error_code SimCaptureCard::streamon(const int& type) {
  if (type != V4L2_BUF_TYPE_VIDEO_CAPTURE || buffers_.empty()) return hal::errno_code(EINVAL);
  if (streaming_) return {};
  streaming_ = true;
  stream_t0_ns_ = clock_.now_ns() + frame_period_ns();  // the first frame needs a frame time
  next_sequence_ = 0;
  if (plugged_streamon_ns_ < 0) plugged_streamon_ns_ = clock_.now_ns();
  return {};
}

std::error_code SimCaptureCard::streamoff(const int& type) {
  if (type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return hal::errno_code(EINVAL);
  streaming_ = false;
  incoming_.clear();
  for (Buffer& b : buffers_) b.queued = b.done = false;
  return {};
}

void SimCaptureCard::fill(Buffer& b, std::uint32_t sequence, std::int64_t t_ns) {
  if (painter_) {
    b.info.bytesused =
        static_cast<std::uint32_t>(std::min(b.length, painter_({b.data.get(), b.length}, fmt_, sequence, t_ns)));
  } else {
    std::memset(b.data.get(), static_cast<int>(sequence & 0xFF), b.length);
    b.info.bytesused = static_cast<std::uint32_t>(b.length);
  }
}

bool SimCaptureCard::advance(std::int64_t now) {
  if (unplugged_) return true;
  if (cfg_.unplug_after_s >= 0 && plugged_streamon_ns_ >= 0 && unplugs_done_ < cfg_.unplugs &&
      now >= plugged_streamon_ns_ + static_cast<std::int64_t>(cfg_.unplug_after_s * 1e9)) {
    unplugged_ = true;
    ++unplugs_done_;
    unplugged_at_ns_ = now;
    streaming_ = false;
    return true;
  }
  if (!streaming_) return false;
  if (cfg_.schedule) {
    for (auto f = cfg_.schedule(next_scheduled_); f && f->deliver_ns <= now; f = cfg_.schedule(++next_scheduled_))
      counters_.frames_lost_no_buffer += !land(f->sequence, f->t_ns, f->deliver_ns);
    return false;
  }
  // A frame lands in the oldest queued buffer as it starts and is complete (can be delivered)
  // one period later; its stamp is the start or the end, plus the jitter of the driver's
  // interrupt. It is painted later, off the path from its completion to the driver (paint).
  const std::int64_t period = frame_period_ns();
  const std::int64_t stamp_at = cfg_.timestamp_end_of_frame ? period : 0;
  for (; frame_due_ns(next_sequence_) <= now; ++next_sequence_) {
    const std::uint32_t seq = next_sequence_;
    if (cfg_.drop_probability > 0 && uniform01(cfg_.seed, kJitterStream, seq, 1) < cfg_.drop_probability) {
      ++counters_.frames_dropped;
      continue;
    }
    const std::int64_t jitter =
        std::llround(cfg_.timestamp_jitter_us * 1e3 * gaussian(cfg_.seed, kJitterStream, seq, 2));
    const std::int64_t t = frame_due_ns(seq) + stamp_at + jitter;
    const bool late = cfg_.late_probability > 0 && uniform01(cfg_.seed, kJitterStream, seq, 3) < cfg_.late_probability;
    const std::int64_t deliver =
        std::max(frame_due_ns(seq) + period, t) + (late ? static_cast<std::int64_t>(cfg_.late_ms * 1e6) : 0);
    if (!land(seq, t, deliver)) {
      ++counters_.frames_lost_no_buffer;
      continue;
    }
    counters_.frames_late += late;
  }
  return false;
}

std::int64_t SimCaptureCard::next_due_ns() const {
  if (!cfg_.schedule) return frame_due_ns(next_sequence_);
  const auto f = cfg_.schedule(next_scheduled_);
  return f ? f->deliver_ns : INT64_MAX;
}

bool SimCaptureCard::land(std::uint32_t sequence, std::int64_t t, std::int64_t deliver_ns) {
  if (incoming_.empty()) return false;
  Buffer& b = buffers_[incoming_.front()];
  incoming_.pop_front();
  b.queued = false;
  b.done = true;
  b.painted = false;
  b.t_ns = t;
  b.info.sequence = sequence;
  b.info.field = fmt_.field;
  b.info.timestamp.tv_sec = t / hal::kNsPerS;
  b.info.timestamp.tv_usec = (t % hal::kNsPerS) / 1000;
  b.info.flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC |
                 (cfg_.timestamp_end_of_frame ? V4L2_BUF_FLAG_TSTAMP_SRC_EOF : V4L2_BUF_FLAG_TSTAMP_SRC_SOE);
  b.deliver_ns = deliver_ns;
  ++counters_.frames_filled;
  return true;
}

void SimCaptureCard::paint(Buffer& b) {
  if (b.painted) return;
  const std::int64_t started = clock_.now_ns();
  fill(b, b.info.sequence, b.t_ns);
  b.painted = true;
  // The quickest of the last paints, with room: painting when the unit is drawing takes longer,
  // and a lead grown from those would start the next paint earlier, during the unit's drawing.
  recent_paints_ns_[paints_++ % recent_paints_ns_.size()] = clock_.now_ns() - started;
  const std::size_t n = std::min<std::size_t>(paints_, recent_paints_ns_.size());
  const std::int64_t quickest =
      *std::min_element(recent_paints_ns_.begin(), recent_paints_ns_.begin() + static_cast<std::ptrdiff_t>(n));
  paint_lead_ns_ = quickest + quickest / 8 + hal::kNsPerMs;
}

std::error_code SimCaptureCard::poll(int timeout_ms) {
  if (!open_) return hal::errno_code(EBADF);
  const std::int64_t deadline = clock_.now_ns() + static_cast<std::int64_t>(timeout_ms) * hal::kNsPerMs;
  for (;;) {
    const std::int64_t now = clock_.now_ns();
    if (advance(now)) return hal::errno_code(ENODEV);
    if (!streaming_ ||
        (incoming_.empty() && std::none_of(buffers_.begin(), buffers_.end(), [](const Buffer& b) { return b.done; })))
      return hal::errno_code(EINVAL);  // V4L2's POLLERR: nothing can ever arrive
    std::int64_t next = next_due_ns();
    for (const Buffer& b : buffers_) {
      if (b.done && b.deliver_ns <= now) return {};
      if (b.done) next = std::min(next, b.deliver_ns);
    }
    // Nothing to deliver: a frame in progress is painted while the driver waits, as late as its
    // painting allows (the card's DMA fills it during the frame and takes no CPU; painted early,
    // the simulated camera's rendering would compete with the unit drawing the frame before).
    bool painted = false;
    for (Buffer& b : buffers_) {
      if (!b.done || b.painted) continue;
      const std::int64_t paint_at = b.deliver_ns - paint_lead_ns_;
      if (now < paint_at) {
        next = std::min(next, paint_at);
        continue;
      }
      paint(b);
      painted = true;
    }
    if (painted) continue;  // time has passed
    if (now >= deadline) return hal::errno_code(ETIMEDOUT);
    clock_.sleep_until_ns(std::min(next, deadline));
  }
}

}  // namespace lapnav::sim
