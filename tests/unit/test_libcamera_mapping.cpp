// The libcamera backend without a camera (none reaches our machines; the backend is untested
// on hardware): format translation, the mapping of a request onto a stream configuration and
// back after a pipeline's validate() has adjusted it, frame durations, the mapping of real
// dmabuf-like memory (memfd) into one contiguous frame that the reference conversion reads,
// and the real camera manager's answers when there is no camera.
#include <gtest/gtest.h>
#include <libcamera/formats.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cmath>
#include <cstring>

#include "lapnav/camera/convert.hpp"
#include "lapnav/camera/libcamera_capture.hpp"
#include "lapnav/camera/libcamera_mapping.hpp"

namespace lapnav::camera {
namespace {

namespace formats = libcamera::formats;

TEST(LibcameraMapping, FormatsTranslateInMemoryByteOrder) {
  const std::vector<std::pair<std::uint32_t, libcamera::PixelFormat>> expected{
      {V4L2_PIX_FMT_YUYV, formats::YUYV},    {V4L2_PIX_FMT_UYVY, formats::UYVY},
      {V4L2_PIX_FMT_NV12, formats::NV12},    {V4L2_PIX_FMT_RGB24, formats::BGR888},
      {V4L2_PIX_FMT_BGR24, formats::RGB888}, {V4L2_PIX_FMT_MJPEG, formats::MJPEG}};
  for (const auto& [v4l2, lc] : expected) {
    EXPECT_EQ(libcamera_format(v4l2), lc) << fourcc_name(v4l2);
    EXPECT_EQ(v4l2_code(lc), v4l2) << lc.toString();
  }
  // DRM's RGB888 is a little-endian word R:G:B from the top, so blue is the first byte:
  // V4L2's BGR24. Getting this backwards paints the liver blue.
  EXPECT_EQ(formats::RGB888.toString(), "RGB888");
  EXPECT_EQ(v4l2_code(formats::RGB888), V4L2_PIX_FMT_BGR24);
  EXPECT_FALSE(libcamera_format(V4L2_PIX_FMT_H264).has_value());
  EXPECT_FALSE(v4l2_code(formats::XRGB8888).has_value());
}

TEST(LibcameraMapping, FrameDurationsAreClampedToTheCamerasLimits) {
  EXPECT_EQ(frame_duration_us(60, std::nullopt), 16667);
  EXPECT_EQ(frame_duration_us(25, std::pair<std::int64_t, std::int64_t>{33333, 1000000}), 40000);
  EXPECT_EQ(frame_duration_us(60, std::pair<std::int64_t, std::int64_t>{33333, 1000000}), 33333);
  EXPECT_EQ(frame_duration_us(0.5, std::pair<std::int64_t, std::int64_t>{33333, 1000000}), 1000000);
}

// A pipeline's validate(), as libcamera's handlers behave: it snaps what it cannot do to what
// it can and says Adjusted, or refuses outright.
class FakeConfiguration : public libcamera::CameraConfiguration {
 public:
  explicit FakeConfiguration(libcamera::PixelFormat fallback = formats::YUYV, bool refuse = false)
      : fallback_(fallback), refuse_(refuse) {
    addConfiguration({});
  }
  Status validate() override {
    if (refuse_) return Invalid;
    Status s = Valid;
    libcamera::StreamConfiguration& c = config_[0];
    if (c.pixelFormat != formats::YUYV && c.pixelFormat != formats::NV12) c.pixelFormat = fallback_, s = Adjusted;
    if (c.size != libcamera::Size(1280, 720) && c.size != libcamera::Size(640, 480)) c.size = {1280, 720}, s = Adjusted;
    if (c.bufferCount < 3 || c.bufferCount > 8) c.bufferCount = std::clamp(c.bufferCount, 3u, 8u), s = Adjusted;
    c.stride = c.pixelFormat == formats::NV12 ? c.size.width : 2 * c.size.width;
    c.frameSize = c.pixelFormat == formats::NV12 ? c.stride * c.size.height * 3 / 2 : c.stride * c.size.height;
    return s;
  }

 private:
  libcamera::PixelFormat fallback_;
  bool refuse_;
};

TEST(LibcameraMapping, AValidatedConfigurationSaysWhatTheCameraChanged) {
  FakeConfiguration config;
  const CaptureRequest asked{.fourcc = V4L2_PIX_FMT_NV12, .width = 1920, .height = 1080, .fps = 60, .buffers = 4};
  ASSERT_TRUE(apply_request(asked, config.at(0)).ok());
  EXPECT_EQ(config.at(0).pixelFormat, formats::NV12);
  const auto status = config.validate();
  EXPECT_EQ(status, libcamera::CameraConfiguration::Adjusted);
  const auto n = negotiated_from(asked, config.at(0), status,
                                 frame_duration_us(60, std::pair<std::int64_t, std::int64_t>{40000, 100000}));
  ASSERT_TRUE(n.ok()) << n.error().message;
  EXPECT_EQ(n.value().fourcc, V4L2_PIX_FMT_NV12);
  EXPECT_EQ(n.value().width, 1280u);
  EXPECT_EQ(n.value().height, 720u);
  EXPECT_EQ(n.value().bytesperline, 1280u);
  EXPECT_EQ(n.value().sizeimage, 1280u * 720 * 3 / 2);
  EXPECT_EQ(n.value().buffers, 4u);
  EXPECT_DOUBLE_EQ(n.value().fps, 25.0);
  EXPECT_EQ(n.value().adjusted, "asked for NV12 1920x1080 at 60 fps, the device gives NV12 1280x720 at 25 fps");

  FakeConfiguration exact;
  const CaptureRequest fits{.fourcc = V4L2_PIX_FMT_YUYV, .width = 640, .height = 480, .fps = 25, .buffers = 4};
  ASSERT_TRUE(apply_request(fits, exact.at(0)).ok());
  const auto same = negotiated_from(fits, exact.at(0), exact.validate(), frame_duration_us(25, std::nullopt));
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same.value().adjusted, "");
  EXPECT_EQ(same.value().bytesperline, 1280u);
}

TEST(LibcameraMapping, WhatCannotBeCapturedIsRefusedByName) {
  libcamera::StreamConfiguration stream;
  auto h264 = apply_request({.fourcc = V4L2_PIX_FMT_H264}, stream);
  ASSERT_FALSE(h264.ok());
  EXPECT_EQ(h264.error().message, "libcamera: lapnav does not capture H264 (YUYV, UYVY, NV12, RGB3, BGR3 or MJPG)");
  EXPECT_FALSE(apply_request({.fps = 0}, stream).ok());
  EXPECT_FALSE(apply_request({.fps = NAN}, stream).ok());

  const CaptureRequest asked{.fourcc = V4L2_PIX_FMT_UYVY, .width = 1280, .height = 720, .fps = 30};
  FakeConfiguration refusing(formats::YUYV, true);
  ASSERT_TRUE(apply_request(asked, refusing.at(0)).ok());
  auto refused = negotiated_from(asked, refusing.at(0), refusing.validate(), 33333);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().message, "libcamera: the camera cannot deliver UYVY 1280x720");

  FakeConfiguration xrgb(formats::XRGB8888);
  ASSERT_TRUE(apply_request(asked, xrgb.at(0)).ok());
  auto unreadable = negotiated_from(asked, xrgb.at(0), xrgb.validate(), 33333);
  ASSERT_FALSE(unreadable.ok());
  EXPECT_EQ(unreadable.error().message, "libcamera: the camera offers XRGB8888 instead, which lapnav does not read");
}

// Memory as a dmabuf exporter hands it out: a file descriptor per plane, with offsets.
int memfd_of(std::size_t bytes, std::uint8_t fill_y, std::uint8_t fill_uv, std::size_t luma) {
  const int fd = memfd_create("lapnav-test-frame", MFD_CLOEXEC);
  EXPECT_GE(fd, 0);
  EXPECT_EQ(ftruncate(fd, static_cast<off_t>(bytes)), 0);
  std::vector<std::uint8_t> bytes_in(bytes, fill_uv);
  std::memset(bytes_in.data(), fill_y, luma);
  EXPECT_EQ(pwrite(fd, bytes_in.data(), bytes, 0), static_cast<ssize_t>(bytes));
  return fd;
}

TEST(LibcameraMapping, ContiguousPlanesMapIntoOneFrameTheConversionReads) {
  constexpr unsigned w = 64, h = 48, luma = w * h;
  int fd = memfd_of(luma * 3 / 2, 235, 128, luma);  // NV12 white
  libcamera::SharedFD shared(std::move(fd));
  // The chroma plane through a second descriptor of the same memory, as exporters often do.
  const libcamera::SharedFD again(shared.get());
  libcamera::FrameBuffer buffer({{shared, 0, luma}, {again, luma, luma / 2}});
  auto memory = MappedFrameBuffer::map(buffer);
  ASSERT_TRUE(memory.ok()) << memory.error().message;
  ASSERT_EQ(memory.value().image().size(), luma * 3 / 2);

  const Negotiated n{
      .fourcc = V4L2_PIX_FMT_NV12, .width = w, .height = h, .bytesperline = w, .sizeimage = luma * 3 / 2, .fps = 30};
  Completion c{.buffer_index = 2,
               .sequence = 7,
               .buffer_timestamp_ns = 5'000'000'000,
               .sensor_timestamp_ns = 4'990'000'000,
               .bytes_used = luma * 3 / 2,
               .t_dequeued_ns = 5'010'000'000};
  auto frame = frame_from_completion(n, c, memory.value());
  ASSERT_TRUE(frame.ok());
  EXPECT_EQ(frame.value().t_capture_ns, 4'990'000'000);  // the sensor's time wins
  EXPECT_EQ(frame.value().t_dequeued_ns, 5'010'000'000);
  EXPECT_EQ(frame.value().sequence, 7u);
  EXPECT_EQ(frame.value().buffer, 2u);
  EXPECT_EQ(frame.value().data.data(), memory.value().image().data());  // no copy
  std::vector<std::uint8_t> rgb(w * h * 3);
  ASSERT_TRUE(convert_to_rgb(frame.value(), rgb).ok());
  EXPECT_EQ(rgb.front(), 255);
  EXPECT_EQ(rgb.back(), 255);

  c.sensor_timestamp_ns.reset();
  EXPECT_EQ(frame_from_completion(n, c, memory.value()).value().t_capture_ns, 5'000'000'000);
  c.bytes_used = luma * 2;
  auto overlong = frame_from_completion(n, c, memory.value());
  ASSERT_FALSE(overlong.ok());
  EXPECT_EQ(overlong.error().message, "libcamera: frame 7 claims 6144 bytes in a buffer of 4608");

  // The mapping outlives a move and unmaps once.
  MappedFrameBuffer moved = std::move(memory.value());
  EXPECT_EQ(moved.image().size(), luma * 3 / 2);
  EXPECT_TRUE(memory.value().image().empty());
}

TEST(LibcameraMapping, PlanesApartInMemoryAreRefused) {
  constexpr unsigned luma = 64 * 48;
  int a = memfd_of(luma, 16, 16, luma), b = memfd_of(luma / 2, 128, 128, 0);
  const libcamera::SharedFD fa(std::move(a)), fb(std::move(b));
  libcamera::FrameBuffer separate({{fa, 0, luma}, {fb, 0, luma / 2}});
  auto r = MappedFrameBuffer::map(separate);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message,
            "libcamera: the camera's image planes lie apart in memory; lapnav takes one contiguous image");
  libcamera::FrameBuffer gap({{fa, 0, luma / 2}, {fa, luma / 2 + 64, luma / 4}});
  EXPECT_FALSE(MappedFrameBuffer::map(gap).ok());
  libcamera::FrameBuffer no_memory({{libcamera::SharedFD(), 0, luma}});
  auto none = MappedFrameBuffer::map(no_memory);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().message, "libcamera: plane 0 has no memory");
}

TEST(LibcameraCapture, TheRealManagerAnswersClearlyWithoutACamera) {
  auto cameras = list_libcamera_cameras();
  ASSERT_TRUE(cameras.ok()) << cameras.error().message;
  if (!cameras.value().empty()) GTEST_SKIP() << "this machine has a libcamera camera";
  LibcameraCapture first(hal::monotonic_clock(), "libcamera");
  auto none = first.open();
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().kind, core::ErrorKind::port_not_found);
  EXPECT_EQ(none.error().message, "libcamera finds no camera");
  LibcameraCapture named(hal::monotonic_clock(), "libcamera:/base/soc/i2c0mux/i2c@1/imx219@10");
  auto absent = named.open();
  ASSERT_FALSE(absent.ok());
  EXPECT_EQ(absent.error().message, "libcamera has no camera '/base/soc/i2c0mux/i2c@1/imx219@10' (cameras: none)");
  LibcameraCapture bogus(hal::monotonic_clock(), "camera0");
  EXPECT_EQ(bogus.open().error().kind, core::ErrorKind::invalid_argument);
  // Nothing is open: every call says so instead of touching a camera.
  EXPECT_FALSE(first.configure({}).ok());
  EXPECT_FALSE(first.next(10).ok());
  EXPECT_FALSE(first.release(Frame{}).ok());
}

}  // namespace
}  // namespace lapnav::camera
