// The simulated capture card against V4L2's semantics (what the kernel and its drivers do),
// on a lockstep clock: enumeration, format negotiation, buffer bookkeeping and its error
// paths, streaming on schedule, losses, faults, unplug and re-plug.
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <vector>

#include "lapnav/sim/lockstep_clock.hpp"
#include "lapnav/sim/sim_capture_card.hpp"

namespace lapnav::sim {
namespace {

constexpr int kCapture = V4L2_BUF_TYPE_VIDEO_CAPTURE;

struct Rig {
  explicit Rig(SimCaptureConfig c = {}, FramePainter p = {}) : card(clock, std::move(c), std::move(p)) {
    EXPECT_FALSE(card.open("sim"));
  }
  std::error_code set_format(std::uint32_t fourcc, std::uint32_t w, std::uint32_t h, v4l2_format* out = nullptr) {
    v4l2_format f{};
    f.type = kCapture;
    f.fmt.pix.pixelformat = fourcc;
    f.fmt.pix.width = w;
    f.fmt.pix.height = h;
    const std::error_code r = card.ioctl(VIDIOC_S_FMT, &f);
    if (out) *out = f;
    return r;
  }
  std::error_code set_fps(int fps) {
    v4l2_streamparm p{};
    p.type = kCapture;
    p.parm.capture.timeperframe = {1, static_cast<std::uint32_t>(fps)};
    return card.ioctl(VIDIOC_S_PARM, &p);
  }
  // REQBUFS, map and queue every buffer; returns the count granted.
  std::uint32_t start(std::uint32_t count) {
    v4l2_requestbuffers r{};
    r.count = count;
    r.type = kCapture;
    r.memory = V4L2_MEMORY_MMAP;
    EXPECT_FALSE(card.ioctl(VIDIOC_REQBUFS, &r));
    maps.assign(r.count, nullptr);
    for (std::uint32_t i = 0; i < r.count; ++i) {
      v4l2_buffer b = buffer(i);
      EXPECT_FALSE(card.ioctl(VIDIOC_QUERYBUF, &b));
      lengths.push_back(b.length);
      maps[i] = card.mmap(b.length, b.m.offset);
      EXPECT_NE(maps[i], nullptr);
      EXPECT_FALSE(card.ioctl(VIDIOC_QBUF, &b));
    }
    int type = kCapture;
    EXPECT_FALSE(card.ioctl(VIDIOC_STREAMON, &type));
    return r.count;
  }
  static v4l2_buffer buffer(std::uint32_t index) {
    v4l2_buffer b{};
    b.index = index;
    b.type = kCapture;
    b.memory = V4L2_MEMORY_MMAP;
    return b;
  }
  // Waits for and dequeues the next frame.
  std::error_code next(v4l2_buffer& b, int timeout_ms = 1000) {
    if (const std::error_code p = card.poll(timeout_ms)) return p;
    b = buffer(0);
    return card.ioctl(VIDIOC_DQBUF, &b);
  }
  LockstepClock clock;
  SimCaptureCard card;
  std::vector<void*> maps;
  std::vector<std::uint32_t> lengths;
};

std::int64_t timestamp_ns(const v4l2_buffer& b) {
  return static_cast<std::int64_t>(b.timestamp.tv_sec) * 1'000'000'000 + b.timestamp.tv_usec * 1000;
}

TEST(SimCaptureCard, EnumeratesCapabilitiesFormatsSizesAndIntervals) {
  Rig rig;
  v4l2_capability cap{};
  ASSERT_FALSE(rig.card.ioctl(VIDIOC_QUERYCAP, &cap));
  EXPECT_TRUE(cap.device_caps & V4L2_CAP_VIDEO_CAPTURE);
  EXPECT_TRUE(cap.device_caps & V4L2_CAP_STREAMING);
  EXPECT_STREQ(reinterpret_cast<const char*>(cap.driver), "lapnav-sim");
  std::vector<std::uint32_t> formats;
  for (v4l2_fmtdesc d{.index = 0, .type = kCapture}; !rig.card.ioctl(VIDIOC_ENUM_FMT, &d);
       d = {.index = d.index + 1, .type = kCapture})
    formats.push_back(d.pixelformat);
  EXPECT_EQ(formats, (std::vector<std::uint32_t>{V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_UYVY, V4L2_PIX_FMT_NV12,
                                                 V4L2_PIX_FMT_RGB24, V4L2_PIX_FMT_BGR24, V4L2_PIX_FMT_MJPEG}));
  std::vector<std::pair<std::uint32_t, std::uint32_t>> sizes;
  for (v4l2_frmsizeenum s{.index = 0, .pixel_format = V4L2_PIX_FMT_NV12}; !rig.card.ioctl(VIDIOC_ENUM_FRAMESIZES, &s);
       s = {.index = s.index + 1, .pixel_format = V4L2_PIX_FMT_NV12}) {
    EXPECT_EQ(s.type, V4L2_FRMSIZE_TYPE_DISCRETE);
    sizes.emplace_back(s.discrete.width, s.discrete.height);
  }
  EXPECT_EQ(sizes.size(), 4u);
  EXPECT_EQ(sizes[1], std::make_pair(768u, 576u));
  std::vector<std::uint32_t> fps;
  for (v4l2_frmivalenum f{.index = 0, .pixel_format = V4L2_PIX_FMT_YUYV, .width = 1920, .height = 1080};
       !rig.card.ioctl(VIDIOC_ENUM_FRAMEINTERVALS, &f); ++f.index)
    fps.push_back(f.discrete.denominator / f.discrete.numerator);
  EXPECT_EQ(fps, (std::vector<std::uint32_t>{25, 30, 50, 60}));
  v4l2_frmivalenum bad{.index = 0, .pixel_format = V4L2_PIX_FMT_YUYV, .width = 640, .height = 480};
  EXPECT_EQ(rig.card.ioctl(VIDIOC_ENUM_FRAMEINTERVALS, &bad), std::errc::invalid_argument);
  EXPECT_EQ(rig.card.ioctl(VIDIOC_LOG_STATUS, nullptr), std::errc::inappropriate_io_control_operation);
}

TEST(SimCaptureCard, FormatRequestsAreAdjustedAndReportedNotRefused) {
  Rig rig;
  v4l2_format f{};
  ASSERT_FALSE(rig.set_format(V4L2_PIX_FMT_H264, 1900, 1000, &f));  // neither is offered
  EXPECT_EQ(f.fmt.pix.pixelformat, V4L2_PIX_FMT_YUYV);
  EXPECT_EQ(f.fmt.pix.width, 1920u);
  EXPECT_EQ(f.fmt.pix.height, 1080u);
  EXPECT_EQ(f.fmt.pix.field, V4L2_FIELD_NONE);
  EXPECT_EQ(f.fmt.pix.bytesperline, 3840u);
  EXPECT_EQ(f.fmt.pix.sizeimage, 3840u * 1080);
  ASSERT_FALSE(rig.set_format(V4L2_PIX_FMT_NV12, 720, 576, &f));
  EXPECT_EQ(f.fmt.pix.field, V4L2_FIELD_INTERLACED);  // PAL comes interlaced
  EXPECT_EQ(f.fmt.pix.sizeimage, 720u * 576 * 3 / 2);
  v4l2_format g{.type = kCapture};
  ASSERT_FALSE(rig.card.ioctl(VIDIOC_G_FMT, &g));
  EXPECT_EQ(g.fmt.pix.pixelformat, V4L2_PIX_FMT_NV12);
  // Frame rates snap to what the mode offers.
  ASSERT_FALSE(rig.set_fps(60));
  EXPECT_EQ(rig.card.frame_period_ns(), 20'000'000u);  // PAL: 50 at most
  ASSERT_FALSE(rig.set_format(V4L2_PIX_FMT_RGB24, 1280, 720));
  ASSERT_FALSE(rig.set_fps(59));
  EXPECT_EQ(rig.card.frame_period_ns(), 1'000'000'000u / 60);
  // Once buffers exist, the format is fixed.
  rig.start(4);
  EXPECT_EQ(rig.set_format(V4L2_PIX_FMT_YUYV, 1920, 1080), std::errc::device_or_resource_busy);
  v4l2_format t{.type = kCapture};
  t.fmt.pix.pixelformat = V4L2_PIX_FMT_BGR24;
  t.fmt.pix.width = 1920;
  t.fmt.pix.height = 1080;
  EXPECT_FALSE(rig.card.ioctl(VIDIOC_TRY_FMT, &t));  // TRY never changes the device
  EXPECT_EQ(rig.set_fps(25), std::errc::device_or_resource_busy);
}

TEST(SimCaptureCard, BufferBookkeepingAndItsErrors) {
  Rig rig;
  ASSERT_FALSE(rig.set_format(V4L2_PIX_FMT_YUYV, 768, 576));
  int type = kCapture;
  EXPECT_EQ(rig.card.ioctl(VIDIOC_STREAMON, &type), std::errc::invalid_argument);  // no buffers
  v4l2_requestbuffers r{.count = 100, .type = kCapture, .memory = V4L2_MEMORY_MMAP};
  ASSERT_FALSE(rig.card.ioctl(VIDIOC_REQBUFS, &r));
  EXPECT_EQ(r.count, 32u);  // clamped to what the card has
  r = {.count = 1, .type = kCapture, .memory = V4L2_MEMORY_MMAP};
  ASSERT_FALSE(rig.card.ioctl(VIDIOC_REQBUFS, &r));
  EXPECT_EQ(r.count, 2u);
  r = {.count = 3, .type = kCapture, .memory = V4L2_MEMORY_USERPTR};
  EXPECT_EQ(rig.card.ioctl(VIDIOC_REQBUFS, &r), std::errc::invalid_argument);
  r = {.count = 3, .type = kCapture, .memory = V4L2_MEMORY_MMAP};
  ASSERT_FALSE(rig.card.ioctl(VIDIOC_REQBUFS, &r));
  std::vector<std::uint32_t> offsets;
  for (std::uint32_t i = 0; i < r.count; ++i) {
    v4l2_buffer b = Rig::buffer(i);
    ASSERT_FALSE(rig.card.ioctl(VIDIOC_QUERYBUF, &b));
    EXPECT_EQ(b.length, 768u * 576 * 2);
    EXPECT_EQ(b.m.offset % 4096, 0u);
    offsets.push_back(b.m.offset);
  }
  EXPECT_NE(offsets[0], offsets[1]);
  EXPECT_EQ(rig.card.mmap(100, offsets[1] + 4096), nullptr);  // no buffer there
  void* m = rig.card.mmap(768 * 576 * 2, offsets[1]);
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(rig.card.ioctl(VIDIOC_REQBUFS, &r), std::errc::device_or_resource_busy);  // still mapped
  v4l2_buffer b = Rig::buffer(1);
  ASSERT_FALSE(rig.card.ioctl(VIDIOC_QBUF, &b));
  EXPECT_EQ(rig.card.ioctl(VIDIOC_QBUF, &b), std::errc::invalid_argument);  // already queued
  b = Rig::buffer(7);
  EXPECT_EQ(rig.card.ioctl(VIDIOC_QBUF, &b), std::errc::invalid_argument);  // no such buffer
  b = Rig::buffer(1);
  EXPECT_EQ(rig.card.ioctl(VIDIOC_DQBUF, &b), std::errc::invalid_argument);  // not streaming
  b = Rig::buffer(1);
  ASSERT_FALSE(rig.card.ioctl(VIDIOC_QUERYBUF, &b));
  EXPECT_TRUE(b.flags & V4L2_BUF_FLAG_QUEUED);
  EXPECT_TRUE(b.flags & V4L2_BUF_FLAG_MAPPED);
  ASSERT_FALSE(rig.card.ioctl(VIDIOC_STREAMON, &type));
  EXPECT_FALSE(rig.card.ioctl(VIDIOC_STREAMON, &type));                               // already on: not an error
  EXPECT_EQ(rig.card.ioctl(VIDIOC_REQBUFS, &r), std::errc::device_or_resource_busy);  // streaming
  ASSERT_FALSE(rig.card.ioctl(VIDIOC_STREAMOFF, &type));
  ASSERT_FALSE(rig.card.munmap(m, 768 * 576 * 2));
  EXPECT_EQ(rig.card.munmap(m, 768 * 576 * 2), std::errc::invalid_argument);
  r.count = 0;
  EXPECT_FALSE(rig.card.ioctl(VIDIOC_REQBUFS, &r));  // frees
}

TEST(SimCaptureCard, StreamsThousandsOfFramesOnScheduleWithoutLosingBuffers) {
  std::vector<std::uint32_t> painted;
  Rig rig({}, [&](std::span<std::uint8_t> img, const v4l2_pix_format& fmt, std::uint32_t seq, std::int64_t) {
    EXPECT_EQ(img.size(), fmt.sizeimage);
    img[0] = static_cast<std::uint8_t>(seq);
    painted.push_back(seq);
    return img.size();
  });
  ASSERT_FALSE(rig.set_format(V4L2_PIX_FMT_NV12, 1920, 1080));
  ASSERT_FALSE(rig.set_fps(60));
  const std::uint32_t n = rig.start(4);
  std::int64_t last_t = 0;
  double worst_jitter_ns = 0;
  for (std::uint32_t i = 0; i < 5000; ++i) {
    v4l2_buffer b{};
    ASSERT_FALSE(rig.next(b)) << i;
    EXPECT_EQ(b.sequence, i);  // requeued at once: nothing lost
    EXPECT_EQ(b.bytesused, 1920u * 1080 * 3 / 2);
    EXPECT_EQ(b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK, V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC);
    EXPECT_EQ(b.flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK, V4L2_BUF_FLAG_TSTAMP_SRC_SOE);
    EXPECT_EQ(static_cast<std::uint8_t*>(rig.maps[b.index])[0], static_cast<std::uint8_t>(i));
    const std::int64_t t = timestamp_ns(b);
    EXPECT_GT(t, last_t);
    last_t = t;
    worst_jitter_ns = std::max(worst_jitter_ns, std::abs(static_cast<double>(t - rig.card.frame_due_ns(b.sequence))));
    ASSERT_FALSE(rig.card.ioctl(VIDIOC_QBUF, &b));
  }
  EXPECT_LT(worst_jitter_ns, 6 * 150e3);  // 6 sigma of the configured 150 us
  EXPECT_GT(worst_jitter_ns, 150e3);      // and there is jitter
  // REQBUFS primes each buffer once; then frames are painted when they fall due, once each:
  // exactly the ones dequeued.
  ASSERT_EQ(painted.size(), 5000u + n);
  for (std::uint32_t i = 0; i < 5000; ++i) ASSERT_EQ(painted[n + i], i);
  EXPECT_EQ(rig.card.counters().frames_lost_no_buffer + rig.card.counters().frames_dropped, 0u);
  // 5000 frames at 60 fps took 83.3 s of the card's time.
  EXPECT_NEAR(static_cast<double>(last_t - rig.card.frame_due_ns(0)), 4999 / 60.0 * 1e9, 1e6);
  // Every buffer is either queued again or was just dequeued: none leaked.
  std::uint32_t queued = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    v4l2_buffer b = Rig::buffer(i);
    ASSERT_FALSE(rig.card.ioctl(VIDIOC_QUERYBUF, &b));
    queued += (b.flags & (V4L2_BUF_FLAG_QUEUED | V4L2_BUF_FLAG_DONE)) != 0;
  }
  EXPECT_EQ(queued, n);
}

TEST(SimCaptureCard, APaintsTimeIsNotOnThePathFromAFramesCompletionToTheDriver) {
  // A card's DMA fills the buffer during the frame: the frame can be dequeued as it completes,
  // a period after its start. A painter that takes 12 ms of the card's time (the simulated
  // camera draws for about that long) must not make it 12 ms late, and it paints each frame
  // once, with the frame's own sequence and exact timestamp.
  constexpr std::int64_t kPaintNs = 12'000'000;
  const LockstepClock* clock = nullptr;  // set once streaming (REQBUFS primes each buffer unclocked)
  std::vector<std::pair<std::uint32_t, std::int64_t>> painted;
  Rig rig({}, [&](std::span<std::uint8_t> img, const v4l2_pix_format&, std::uint32_t seq, std::int64_t t) {
    img[0] = static_cast<std::uint8_t>(seq);
    if (!clock) return img.size();
    painted.emplace_back(seq, t);
    clock->advance_ns(kPaintNs);
    return img.size();
  });
  ASSERT_EQ(rig.start(4), 4u);
  clock = &rig.clock;
  const std::int64_t period = rig.card.frame_period_ns();
  std::int64_t latest_after_first = 0;
  for (std::uint32_t i = 0; i < 100; ++i) {
    v4l2_buffer b{};
    ASSERT_FALSE(rig.next(b)) << i;
    ASSERT_EQ(b.sequence, i);
    EXPECT_EQ(static_cast<std::uint8_t*>(rig.maps[b.index])[0], static_cast<std::uint8_t>(i));
    const std::int64_t late = rig.clock.now_ns() - (rig.card.frame_due_ns(i) + period);
    EXPECT_GE(late, 0) << i;  // never before it is complete
    // The first frame is painted as it is dequeued: no paint had been timed yet to lead it by.
    if (i > 0) latest_after_first = std::max(latest_after_first, late);
    ASSERT_FALSE(rig.card.ioctl(VIDIOC_QBUF, &b));
    ASSERT_EQ(painted.size(), i + 1);
    EXPECT_EQ(painted[i].first, i);
    EXPECT_NEAR(static_cast<double>(painted[i].second), static_cast<double>(timestamp_ns(b)),
                1000.0);  // the stamp is in us
  }
  EXPECT_EQ(latest_after_first, 0);
  // A driver that dequeues without ever waiting in poll still gets the frame's picture.
  rig.clock.advance_ns(2 * period);
  v4l2_buffer b = Rig::buffer(0);
  ASSERT_FALSE(rig.card.ioctl(VIDIOC_DQBUF, &b));
  EXPECT_EQ(b.sequence, 100u);
  EXPECT_EQ(static_cast<std::uint8_t*>(rig.maps[b.index])[0], std::uint8_t{100});
  ASSERT_EQ(painted.size(), 101u);
  EXPECT_EQ(painted[100].first, 100u);
  EXPECT_EQ(rig.card.counters().frames_lost_no_buffer, 0u);
}

TEST(SimCaptureCard, FramesWithNoBufferAreLostAndShowAsSequenceGaps) {
  SimCaptureConfig c;
  c.drop_probability = 0.05;
  Rig rig(c);
  ASSERT_EQ(rig.start(3), 3u);
  std::uint32_t expected = 0, gaps = 0;
  for (int i = 0; i < 2000; ++i) {
    v4l2_buffer b{};
    ASSERT_FALSE(rig.next(b));
    gaps += b.sequence - expected;
    expected = b.sequence + 1;
    if (i % 100 == 0) rig.clock.advance_ns(200'000'000);  // the consumer stalls: 5 frames, 3 buffers
    ASSERT_FALSE(rig.card.ioctl(VIDIOC_QBUF, &b));
  }
  const auto& k = rig.card.counters();
  EXPECT_GT(k.frames_dropped, 50u);
  EXPECT_GT(k.frames_lost_no_buffer, 20u);
  EXPECT_EQ(gaps, k.frames_dropped + k.frames_lost_no_buffer);
}

TEST(SimCaptureCard, AScheduleGivesItsFramesWhenDueAndNoneOfTheCardsOwn) {
  // A replay's frames: sequence numbers with a gap, their own timestamps, two due at once.
  const std::vector<ScheduledFrame> frames = {{7, 1'000'000'000, 1'050'000'000},
                                              {9, 1'080'000'123, 1'120'000'000},
                                              {10, 1'120'000'000, 1'120'000'000},
                                              {11, 1'160'000'000, 1'300'000'000}};
  bool known = false;  // nothing is due until the schedule knows its times
  SimCaptureConfig c;
  c.drop_probability = 0.5;  // the card's own faults do not apply
  c.schedule = [&](std::size_t i) { return known && i < frames.size() ? std::optional(frames[i]) : std::nullopt; };
  Rig rig(c);
  ASSERT_EQ(rig.start(2), 2u);
  v4l2_buffer b{};
  EXPECT_EQ(rig.next(b, 100), std::errc::timed_out);
  known = true;
  std::vector<std::pair<std::uint32_t, std::int64_t>> got;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    ASSERT_FALSE(rig.next(b, 1000));
    EXPECT_EQ(rig.clock.now_ns(), std::max<std::int64_t>(frames[i].deliver_ns, 1'100'000'000)) << i;
    got.emplace_back(b.sequence, timestamp_ns(b));
    ASSERT_FALSE(rig.card.ioctl(VIDIOC_QBUF, &b));
  }
  EXPECT_EQ(got, (std::vector<std::pair<std::uint32_t, std::int64_t>>{
                     {7, 1'000'000'000}, {9, 1'080'000'000}, {10, 1'120'000'000}, {11, 1'160'000'000}}));
  EXPECT_EQ(rig.next(b, 500), std::errc::timed_out);  // the schedule's end
  EXPECT_EQ(rig.card.counters().frames_dropped, 0u);
  EXPECT_EQ(rig.card.counters().frames_filled, 4u);
}

TEST(SimCaptureCard, StreamoffReturnsEveryBufferAndRestartsTheSequence) {
  Rig rig;
  const std::uint32_t n = rig.start(4);
  v4l2_buffer b{};
  for (int i = 0; i < 10; ++i) {
    ASSERT_FALSE(rig.next(b));
    ASSERT_FALSE(rig.card.ioctl(VIDIOC_QBUF, &b));
  }
  int type = kCapture;
  ASSERT_FALSE(rig.card.ioctl(VIDIOC_STREAMOFF, &type));
  b = Rig::buffer(0);
  EXPECT_EQ(rig.card.ioctl(VIDIOC_DQBUF, &b), std::errc::invalid_argument);
  EXPECT_EQ(rig.card.poll(10), std::errc::invalid_argument);
  for (std::uint32_t i = 0; i < n; ++i) {
    b = Rig::buffer(i);
    ASSERT_FALSE(rig.card.ioctl(VIDIOC_QUERYBUF, &b));
    EXPECT_FALSE(b.flags & (V4L2_BUF_FLAG_QUEUED | V4L2_BUF_FLAG_DONE));
    ASSERT_FALSE(rig.card.ioctl(VIDIOC_QBUF, &b));
  }
  ASSERT_FALSE(rig.card.ioctl(VIDIOC_STREAMON, &type));
  ASSERT_FALSE(rig.next(b));
  EXPECT_EQ(b.sequence, 0u);
}

TEST(SimCaptureCard, LateDeliveryKeepsTheCaptureTimestamp) {
  SimCaptureConfig c;
  c.late_probability = 0.2;
  c.late_ms = 30;
  c.timestamp_end_of_frame = true;
  Rig rig(c);
  rig.start(8);
  int late = 0;
  for (int i = 0; i < 500; ++i) {
    v4l2_buffer b{};
    ASSERT_FALSE(rig.next(b));
    EXPECT_EQ(b.flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK, V4L2_BUF_FLAG_TSTAMP_SRC_EOF);
    // End of frame: one frame time after the frame began.
    const double since_start = static_cast<double>(timestamp_ns(b) - rig.card.frame_due_ns(b.sequence));
    EXPECT_NEAR(since_start, 40e6, 1e6);
    late += rig.clock.now_ns() - timestamp_ns(b) > 25'000'000;
    ASSERT_FALSE(rig.card.ioctl(VIDIOC_QBUF, &b));
  }
  EXPECT_GT(late, 50);
  EXPECT_EQ(rig.card.counters().frames_late, static_cast<std::uint64_t>(late));
}

TEST(SimCaptureCard, UnplugFailsEveryCallUntilReplugged) {
  SimCaptureConfig c;
  c.unplug_after_s = 2.0;
  c.replug_after_s = 1.0;
  Rig rig(c);
  rig.start(4);
  int frames = 0;
  std::error_code result;
  for (;;) {
    v4l2_buffer b{};
    result = rig.next(b);
    if (result) break;
    ++frames;
    ASSERT_FALSE(rig.card.ioctl(VIDIOC_QBUF, &b));
  }
  EXPECT_EQ(result, std::errc::no_such_device);
  EXPECT_NEAR(frames, 50, 2);  // two seconds at 25 fps
  v4l2_capability cap{};
  EXPECT_EQ(rig.card.ioctl(VIDIOC_QUERYCAP, &cap), std::errc::no_such_device);
  EXPECT_EQ(rig.card.mmap(rig.lengths[0], 0), nullptr);
  // The application's mappings stay valid until it unmaps them.
  static_cast<std::uint8_t*>(rig.maps[0])[0] = 7;
  rig.card.close();
  EXPECT_EQ(rig.card.open("sim"), std::errc::no_such_file_or_directory);
  rig.clock.advance_ns(1'100'000'000);
  ASSERT_FALSE(rig.card.open("sim"));
  for (std::size_t i = 0; i < rig.maps.size(); ++i) EXPECT_FALSE(rig.card.munmap(rig.maps[i], rig.lengths[i]));
  rig.maps.clear();
  rig.lengths.clear();
  rig.start(4);
  v4l2_buffer b{};
  EXPECT_FALSE(rig.next(b));
  EXPECT_EQ(b.sequence, 0u);
}

}  // namespace
}  // namespace lapnav::sim
