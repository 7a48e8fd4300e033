#pragma once
// A simulated V4L2 capture card behind hal::VideoDevice: the calls a capture driver
// makes, with the kernel's semantics, in user space.
//   QUERYCAP; ENUM_FMT, ENUM_FRAMESIZES, ENUM_FRAMEINTERVALS (discrete); G/S/TRY_FMT, which
//   adjust what they cannot do to the nearest mode and report it, as drivers do; G/S_PARM;
//   REQBUFS (count clamped to 2..max; 0 frees; EBUSY while streaming or mapped; each buffer is
//   painted once, which primes the painter for the format), QUERYBUF,
//   mmap/munmap, QBUF (EINVAL for a bad index or a buffer already queued), DQBUF (EAGAIN when
//   nothing is ready, the device being non-blocking), STREAMON/STREAMOFF (STREAMOFF returns
//   every buffer to the application and restarts the sequence). Anything else: ENOTTY.
// Frames fall due on the card's own schedule at the configured rate, whether or not a buffer
// is queued. As on real hardware, a frame lands in the oldest queued buffer as it starts (none
// queued: the frame is lost, its sequence number skipped) and can be dequeued once complete, a
// frame period later; its timestamp is CLOCK_MONOTONIC at its start (or end) with Gaussian
// jitter. Its picture is painted while the driver waits (poll), just before the frame
// completes (by the time the last paints took, with room), or as it is dequeued if the driver
// never waited: a card's DMA fills the buffer during the frame, so the painting's time is kept
// off the path from the frame's completion to the driver. Faults: dropped frames, late
// delivery, unplug (every call then fails with ENODEV until close; open fails until the
// re-plug time), as often as asked.
// Frames are produced when the driver asks (poll, DQBUF), from the injected clock: no thread.
#include <linux/videodev2.h>

#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "lapnav/hal/clock.hpp"
#include "lapnav/hal/video_device.hpp"

namespace lapnav::sim {

struct CaptureMode {
  std::uint32_t width, height;
  v4l2_field field;
  std::vector<int> fps;
};

// A recorded stream's frames in place of the card's own (a replay): the index-th frame's
// sequence number, timestamp and when it can be dequeued, on the card's clock; none while there
// is no such frame (yet).
struct ScheduledFrame {
  std::uint32_t sequence = 0;
  std::int64_t t_ns = 0, deliver_ns = 0;
};
using FrameSchedule = std::function<std::optional<ScheduledFrame>(std::size_t index)>;

// What a frame shows: fills `image` (the format's layout, at most sizeimage bytes) and returns
// the bytes it used (a compressed frame uses fewer).
using FramePainter = std::function<std::size_t(std::span<std::uint8_t> image, const v4l2_pix_format& fmt,
                                               std::uint32_t sequence, std::int64_t t_ns)>;

struct SimCaptureConfig {
  std::vector<std::uint32_t> formats = {V4L2_PIX_FMT_YUYV,  V4L2_PIX_FMT_UYVY,  V4L2_PIX_FMT_NV12,
                                        V4L2_PIX_FMT_RGB24, V4L2_PIX_FMT_BGR24, V4L2_PIX_FMT_MJPEG};
  // PAL (interlaced) and HD, as a capture card offers them.
  std::vector<CaptureMode> modes = {{720, 576, V4L2_FIELD_INTERLACED, {25, 50}},
                                    {768, 576, V4L2_FIELD_INTERLACED, {25, 50}},
                                    {1280, 720, V4L2_FIELD_NONE, {25, 30, 50, 60}},
                                    {1920, 1080, V4L2_FIELD_NONE, {25, 30, 50, 60}}};
  std::uint32_t max_buffers = 32;
  bool timestamp_end_of_frame = false;  // V4L2_BUF_FLAG_TSTAMP_SRC_EOF instead of SOE
  double timestamp_jitter_us = 150.0;
  std::uint64_t seed = 1;
  double drop_probability = 0.0;  // the card loses the frame (sequence skipped)
  double late_probability = 0.0;  // delivered late_ms after its timestamp
  double late_ms = 30.0;
  double unplug_after_s = -1;   // this long after the first STREAMON since plugged in; < 0: never
  double replug_after_s = 1.0;  // after the unplug
  int unplugs = 1;              // how many times it is unplugged
  // Given, the frames it says replace the card's own, its drops, jitter and late frames: each
  // lands in the oldest queued buffer when it can be dequeued (none queued: lost).
  FrameSchedule schedule;
};

// Where the card's buffers are: allocated (freed buffers live on while mapped, as in the
// kernel), mapped (the mappings held), and with the card (queued, filled or waiting).
struct BufferCensus {
  std::size_t allocated = 0, mapped = 0, with_card = 0;
};

struct SimCaptureCounters {
  std::uint64_t frames_filled = 0, frames_lost_no_buffer = 0, frames_dropped = 0, frames_late = 0;
};

class SimCaptureCard final : public hal::VideoDevice {
 public:
  SimCaptureCard(const hal::Clock& clock, SimCaptureConfig config = {}, FramePainter painter = {});
  ~SimCaptureCard() override;

  std::error_code open(const char* path) override;
  std::error_code ioctl(unsigned long request, void* arg) override;
  void* mmap(std::size_t length, std::int64_t offset) override;
  std::error_code munmap(void* addr, std::size_t length) override;
  std::error_code poll(int timeout_ms) override;
  void close() override;
  bool is_open() const override { return open_; }

  const SimCaptureCounters& counters() const { return counters_; }
  BufferCensus census() const;
  std::uint32_t frame_period_ns() const;
  // The true start-of-frame time of frame `sequence` of the current stream (before jitter).
  std::int64_t frame_due_ns(std::uint32_t sequence) const;

 private:
  struct Buffer {
    std::unique_ptr<std::uint8_t[]> data;
    std::size_t length = 0;
    std::int64_t offset = 0;
    bool queued = false, done = false;  // done: holds a frame (in progress, or complete once deliver_ns)
    bool painted = true;                // the frame's picture is in it
    int mappings = 0;
    v4l2_buffer info{};
    std::int64_t deliver_ns = 0;  // a late frame becomes dequeuable only then
    std::int64_t t_ns = 0;        // the frame's timestamp, exact
  };

  std::error_code query_cap(v4l2_capability& cap) const;
  std::error_code enum_fmt(v4l2_fmtdesc& d) const;
  std::error_code enum_sizes(v4l2_frmsizeenum& s) const;
  std::error_code enum_intervals(v4l2_frmivalenum& f) const;
  std::error_code try_fmt(v4l2_format& f) const;
  std::error_code set_fmt(v4l2_format& f);
  std::error_code parm(v4l2_streamparm& p, bool set);
  std::error_code reqbufs(v4l2_requestbuffers& r);
  std::error_code querybuf(v4l2_buffer& b) const;
  std::error_code qbuf(v4l2_buffer& b);
  std::error_code dqbuf(v4l2_buffer& b);
  std::error_code streamon(const int& type);
  std::error_code streamoff(const int& type);
  // Produces every frame due by `now`; true once the card is unplugged.
  bool advance(std::int64_t now);
  // When the next frame falls due: its start, or a scheduled frame's delivery.
  std::int64_t next_due_ns() const;
  bool land(std::uint32_t sequence, std::int64_t t_ns, std::int64_t deliver_ns);  // false: no buffer queued
  const CaptureMode* mode_for(std::uint32_t w, std::uint32_t h) const;
  void fill(Buffer& b, std::uint32_t sequence, std::int64_t t_ns);
  void paint(Buffer& b);  // the frame it holds, once

  const hal::Clock& clock_;
  SimCaptureConfig cfg_;
  FramePainter painter_;
  SimCaptureCounters counters_;
  bool open_ = false, streaming_ = false, unplugged_ = false;
  std::int64_t plugged_streamon_ns_ = -1, unplugged_at_ns_ = 0;  // the first STREAMON since plugged in
  int unplugs_done_ = 0;
  v4l2_pix_format fmt_{};
  int fps_ = 25;
  std::vector<Buffer> buffers_;
  std::deque<std::uint32_t> incoming_;  // queued by the application, in order
  std::int64_t stream_t0_ns_ = 0;
  std::uint32_t next_sequence_ = 0;
  std::size_t next_scheduled_ = 0;                   // the schedule's next frame
  std::int64_t paint_lead_ns_ = 0;                   // how long before its delivery a frame is painted
  std::array<std::int64_t, 16> recent_paints_ns_{};  // how long the last paints took
  std::size_t paints_ = 0;
};

// Bytes per line and image size of a format (the layouts this card produces; for MJPEG, no
// lines and the most a frame may take).
bool pixel_layout(std::uint32_t fourcc, std::uint32_t width, std::uint32_t height, std::uint32_t& bytesperline,
                  std::uint32_t& sizeimage);

}  // namespace lapnav::sim
