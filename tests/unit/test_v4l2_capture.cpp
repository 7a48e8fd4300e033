// The V4L2 capture driver against the simulated capture card (the same calls it makes to the
// kernel): enumeration, negotiation reported honestly, streaming with the card's true frame
// times, zero-copy buffers, drop counting, and reconnect after an unplug.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <set>

#include "lapnav/camera/capture_supervisor.hpp"
#include "lapnav/camera/v4l2_capture.hpp"
#include "lapnav/hal/video_device.hpp"
#include "lapnav/sim/lockstep_clock.hpp"
#include "lapnav/sim/sim_capture_card.hpp"

namespace lapnav::camera {
namespace {

// The card paints each frame's sequence number into its first four bytes.
std::size_t paint_sequence(std::span<std::uint8_t> img, const v4l2_pix_format&, std::uint32_t seq, std::int64_t) {
  std::memcpy(img.data(), &seq, sizeof seq);
  return img.size();
}

struct Rig {
  explicit Rig(sim::SimCaptureConfig c = {}) : card(clock, std::move(c), paint_sequence), capture(card, clock, "sim") {}
  sim::LockstepClock clock;
  sim::SimCaptureCard card;
  V4l2Capture capture;
};

TEST(V4l2Capture, EnumeratesEveryModeOfTheCard) {
  Rig rig;
  auto info = rig.capture.open();
  ASSERT_TRUE(info.ok()) << info.error().message;
  EXPECT_EQ(info.value().driver, "lapnav-sim");
  EXPECT_EQ(info.value().modes.size(), 6u * 4u);  // 6 formats x 4 sizes
  const auto& m = info.value().modes.back();
  EXPECT_EQ(fourcc_name(m.fourcc), "MJPG");
  EXPECT_EQ(m.width, 1920u);
  EXPECT_EQ(m.fps, (std::vector<double>{25, 30, 50, 60}));
}

TEST(V4l2Capture, NegotiationSaysWhatTheDeviceChanged) {
  Rig rig;
  ASSERT_TRUE(rig.capture.open().ok());
  auto exact =
      rig.capture.configure({.fourcc = V4L2_PIX_FMT_NV12, .width = 1280, .height = 720, .fps = 50, .buffers = 4});
  ASSERT_TRUE(exact.ok());
  EXPECT_TRUE(exact.value().adjusted.empty()) << exact.value().adjusted;
  EXPECT_EQ(exact.value().sizeimage, 1280u * 720 * 3 / 2);
  rig.capture.close();
  ASSERT_TRUE(rig.capture.open().ok());
  auto adjusted =
      rig.capture.configure({.fourcc = V4L2_PIX_FMT_H264, .width = 720, .height = 576, .fps = 60, .buffers = 4});
  ASSERT_TRUE(adjusted.ok());
  EXPECT_EQ(adjusted.value().adjusted, "asked for H264 720x576 at 60 fps, the device gives YUYV 720x576 at 50 fps");
  EXPECT_EQ(adjusted.value().field, FieldOrder::interlaced);
}

TEST(V4l2Capture, FramesCarryTheCardsTimesAndPointIntoItsBuffers) {
  for (bool end_of_frame : {false, true}) {
    SCOPED_TRACE(end_of_frame ? "end-of-frame stamps" : "start-of-frame stamps");
    sim::SimCaptureConfig c;
    c.timestamp_end_of_frame = end_of_frame;
    Rig rig(c);
    ASSERT_TRUE(rig.capture.open().ok());
    ASSERT_TRUE(rig.capture.configure({.fourcc = V4L2_PIX_FMT_YUYV, .width = 1920, .height = 1080, .fps = 60}).ok());
    std::set<const std::uint8_t*> buffers;
    double worst = 0;
    std::int64_t last = 0;
    for (std::uint32_t i = 0; i < 3000; ++i) {
      auto f = rig.capture.next(200);
      ASSERT_TRUE(f.ok()) << f.error().message;
      const Frame& fr = f.value();
      EXPECT_EQ(fr.sequence, i);
      std::uint32_t painted = 0;
      std::memcpy(&painted, fr.data.data(), sizeof painted);
      EXPECT_EQ(painted, i);
      EXPECT_EQ(fr.data.size(), 1920u * 1080 * 2);
      buffers.insert(fr.data.data());
      // Start of frame in both cases: the driver moves end-of-frame stamps back a period.
      worst = std::max(worst, std::abs(static_cast<double>(fr.t_capture_ns - rig.card.frame_due_ns(fr.sequence))));
      EXPECT_GT(fr.t_capture_ns, last);
      EXPECT_GE(fr.t_dequeued_ns, fr.t_capture_ns);
      last = fr.t_capture_ns;
      ASSERT_TRUE(rig.capture.release(fr).ok());
    }
    EXPECT_LT(worst, 1e6);          // the card's 150 us jitter, not a frame period
    EXPECT_EQ(buffers.size(), 4u);  // the driver's own buffers: no copies
    EXPECT_EQ(rig.capture.counters().dropped, 0u);
    EXPECT_EQ(rig.capture.counters().frames, 3000u);
  }
}

TEST(V4l2Capture, LostFramesAreCountedFromSequenceGaps) {
  sim::SimCaptureConfig c;
  c.drop_probability = 0.03;
  Rig rig(c);
  ASSERT_TRUE(rig.capture.open().ok());
  ASSERT_TRUE(rig.capture.configure({.fps = 30, .buffers = 3}).ok());
  for (int i = 0; i < 2000; ++i) {
    auto f = rig.capture.next(500);
    ASSERT_TRUE(f.ok());
    if (i % 200 == 0) rig.clock.advance_ns(300'000'000);  // a slow consumer: the card runs dry
    ASSERT_TRUE(rig.capture.release(f.value()).ok());
  }
  const auto& card = rig.card.counters();
  EXPECT_GT(card.frames_dropped, 30u);
  EXPECT_GT(card.frames_lost_no_buffer, 20u);
  EXPECT_EQ(rig.capture.counters().dropped, card.frames_dropped + card.frames_lost_no_buffer);
}

TEST(V4l2Capture, ReconnectsAfterAnUnplugWithBackoff) {
  sim::SimCaptureConfig c;
  c.unplug_after_s = 1.0;
  c.replug_after_s = 2.0;
  Rig rig(c);
  CaptureSupervisor sup(rig.capture, rig.clock, {.fps = 25});
  ASSERT_TRUE(sup.connect().ok());
  const std::int64_t t0 = rig.clock.now_ns();
  int before = 0, after = 0;
  std::int64_t lost_at = 0, back_at = 0;
  std::string why;
  while (rig.clock.now_ns() < t0 + 6'000'000'000) {
    auto f = sup.next(100);
    if (!f) {
      if (sup.reconnecting() && lost_at == 0) {
        lost_at = rig.clock.now_ns() - t0;
        why = sup.last_error()->message;
      }
      continue;
    }
    if (lost_at != 0 && back_at == 0) back_at = rig.clock.now_ns() - t0;
    (lost_at ? after : before)++;
    ASSERT_TRUE(sup.release(*f).ok());
  }
  EXPECT_NEAR(before, 25, 2);  // a second of frames, then the card went away
  EXPECT_NEAR(static_cast<double>(lost_at), 1e9, 0.1e9);
  EXPECT_EQ(why, "sim: the video device is gone (poll: No such device): unplugged or powered off");
  // Re-plugged at 3 s; attempts back off 0.1, 0.2, 0.4, 0.8, 1.6 s, so the one at 4.1 s opens it.
  EXPECT_NEAR(static_cast<double>(back_at), 4.1e9 + 0.08e9, 0.05e9);
  EXPECT_NEAR(after, (6.0 - 4.18) * 25, 2);
  EXPECT_EQ(sup.counters().device_losses, 1u);
  EXPECT_EQ(sup.counters().reconnects, 1u);
}

// Thousands of 1080p frames through ten unplugs: every buffer is back with the card after each
// release, every mapping is undone at each reconnect, and none is left after close.
TEST(V4l2Capture, NoBufferLeaksAcrossThousandsOfFramesAndTenReconnects) {
  sim::SimCaptureConfig c;
  c.unplug_after_s = 10.0;
  c.replug_after_s = 0.3;
  c.unplugs = 10;
  Rig rig(c);
  CaptureSupervisor sup(rig.capture, rig.clock, {.fps = 60, .buffers = 5});
  ASSERT_TRUE(sup.connect().ok());
  std::uint64_t frames = 0;
  std::int64_t last_t = 0;
  while (sup.counters().reconnects < 10 || rig.clock.now_ns() < 115'000'000'000) {
    ASSERT_LT(rig.clock.now_ns(), 200'000'000'000) << "stuck: " << (sup.last_error() ? sup.last_error()->message : "");
    auto f = sup.next(100);
    if (!f) continue;
    const sim::BufferCensus held = rig.card.census();
    ASSERT_EQ(held.allocated, 5u);
    ASSERT_EQ(held.mapped, 5u);
    ASSERT_EQ(held.with_card, 4u);  // all but the one in our hands
    ASSERT_GT(f->t_capture_ns, last_t);
    last_t = f->t_capture_ns;
    ++frames;
    ASSERT_TRUE(sup.release(*f).ok());
    ASSERT_EQ(rig.card.census().with_card, 5u);
  }
  EXPECT_GT(frames, 6000u);
  EXPECT_EQ(sup.counters().frames, frames);
  EXPECT_EQ(sup.counters().dropped, 0u);
  EXPECT_EQ(sup.counters().device_losses, 10u);
  EXPECT_EQ(sup.counters().reconnects, 10u);
  rig.capture.close();
  const sim::BufferCensus after = rig.card.census();
  EXPECT_EQ(after.allocated, 0u);
  EXPECT_EQ(after.mapped, 0u);
}

TEST(SequenceGaps, CountsLostFramesAcrossTheCountersWrap) {
  SequenceGaps gaps;
  EXPECT_EQ(gaps.lost_before(0xFFFFFFFDu), 0u);  // the first says nothing
  EXPECT_EQ(gaps.lost_before(0xFFFFFFFEu), 0u);
  EXPECT_EQ(gaps.lost_before(1u), 2u);  // 0xFFFFFFFF and 0 were lost
  EXPECT_EQ(gaps.lost_before(1u), 0u);  // a repeat is not a loss
  EXPECT_EQ(gaps.lost_before(0u), 0u);  // nor a step back (a restarted device)
  EXPECT_EQ(gaps.lost_before(5u), 4u);
  gaps.restart();
  EXPECT_EQ(gaps.lost_before(100u), 0u);
}

// The card, with one DQBUF answer corrupted as a buggy driver might: a buffer index it never
// gave, or more bytes than the buffer holds.
class CorruptingDevice final : public hal::VideoDevice {
 public:
  CorruptingDevice(hal::VideoDevice& inner, std::function<void(v4l2_buffer&)> corrupt)
      : inner_(inner), corrupt_(std::move(corrupt)) {}
  std::error_code open(const char* path) override { return inner_.open(path); }
  std::error_code ioctl(unsigned long request, void* arg) override {
    const std::error_code r = inner_.ioctl(request, arg);
    if (request == VIDIOC_DQBUF && !r && corrupt_) {
      corrupt_(*static_cast<v4l2_buffer*>(arg));
      corrupt_ = nullptr;
    }
    return r;
  }
  void* mmap(std::size_t length, std::int64_t offset) override { return inner_.mmap(length, offset); }
  std::error_code munmap(void* addr, std::size_t length) override { return inner_.munmap(addr, length); }
  std::error_code poll(int timeout_ms) override { return inner_.poll(timeout_ms); }
  void close() override { inner_.close(); }
  bool is_open() const override { return inner_.is_open(); }

 private:
  hal::VideoDevice& inner_;
  std::function<void(v4l2_buffer&)> corrupt_;
};

TEST(V4l2Capture, ADequeuedBufferOutsideTheMappingsIsRefusedNotRead) {
  const std::pair<std::function<void(v4l2_buffer&)>, std::string> cases[] = {
      {[](v4l2_buffer& b) { b.index = 99; }, "sim: the device dequeued buffer 99 of 3"},
      {[](v4l2_buffer& b) { b.bytesused = b.length + 1; },
       "sim: the device dequeued 4147201 bytes in a buffer of 4147200"},
  };
  for (const auto& [corrupt, message] : cases) {
    sim::LockstepClock clock;
    sim::SimCaptureCard card(clock, {}, paint_sequence);
    CorruptingDevice device(card, corrupt);
    V4l2Capture capture(device, clock, "sim");
    ASSERT_TRUE(capture.open().ok());
    ASSERT_TRUE(capture.configure({.fps = 30, .buffers = 3}).ok());
    auto bad = capture.next(500);
    ASSERT_FALSE(bad.ok());
    EXPECT_EQ(bad.error().kind, core::ErrorKind::protocol);
    EXPECT_EQ(bad.error().message, message);
    EXPECT_EQ(capture.counters().dropped, 1u);
    // The stream goes on: the next frames are whole, and no buffer went missing.
    for (int i = 0; i < 10; ++i) {
      auto f = capture.next(500);
      ASSERT_TRUE(f.ok()) << f.error().message;
      ASSERT_TRUE(capture.release(f.value()).ok());
    }
    EXPECT_EQ(card.census().allocated, 3u);
  }
}

TEST(V4l2Capture, ClearErrorsForDevicesThatAreNotThere) {
  hal::LinuxVideoDevice dev;
  V4l2Capture none(dev, hal::monotonic_clock(), "/dev/video-lapnav-absent");
  auto r = none.open();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, core::ErrorKind::port_not_found);
  EXPECT_EQ(r.error().message,
            "cannot open /dev/video-lapnav-absent: No such file or directory (no such video device)");
  V4l2Capture null(dev, hal::monotonic_clock(), "/dev/null");  // the real kernel says ENOTTY
  r = null.open();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "/dev/null is not a V4L2 device");
  EXPECT_FALSE(dev.is_open());
}

}  // namespace
}  // namespace lapnav::camera
