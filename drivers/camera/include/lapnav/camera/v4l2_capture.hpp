#pragma once
// V4L2 capture over the hal::VideoDevice seam (issue 4), identical on the kernel and on the
// simulated card: enumerate, negotiate, mmap streaming, DQBUF with a poll timeout.
//   open():       QUERYCAP (must be a streaming capture device), then ENUM_FMT x
//                 ENUM_FRAMESIZES x ENUM_FRAMEINTERVALS into DeviceInfo.
//   configure():  S_FMT and S_PARM; a device adjusts what it cannot do and says so, and the
//                 adjustment is reported in Negotiated, never hidden. Then REQBUFS, QUERYBUF,
//                 mmap, QBUF of every buffer, STREAMON.
//   next():       poll, DQBUF. The frame's time is the buffer timestamp, moved to the start of
//                 the frame when the device stamps the end (V4L2_BUF_FLAG_TSTAMP_SRC_EOF: less
//                 one frame period); sequence gaps count as dropped frames.
//   release():    QBUF at once, so the device never runs dry because of us.
// ENODEV/EIO from any call is device loss (ErrorKind::port_io); CaptureSupervisor reconnects.
#include <linux/videodev2.h>

#include <string>
#include <vector>

#include "lapnav/camera/frame.hpp"
#include "lapnav/core/result.hpp"
#include "lapnav/hal/clock.hpp"
#include "lapnav/hal/video_device.hpp"

namespace lapnav::camera {

struct DeviceMode {
  std::uint32_t fourcc, width, height;
  std::vector<double> fps;
};

struct DeviceInfo {
  std::string driver, card, bus;
  std::vector<DeviceMode> modes;
};

struct CaptureRequest {
  std::uint32_t fourcc = V4L2_PIX_FMT_YUYV;
  std::uint32_t width = 1920, height = 1080;
  double fps = 60;
  std::uint32_t buffers = 4;
};

struct Negotiated {
  std::uint32_t fourcc = 0, width = 0, height = 0, bytesperline = 0, sizeimage = 0;
  FieldOrder field = FieldOrder::progressive;
  double fps = 0;
  std::uint32_t buffers = 0;
  std::string adjusted;  // empty when the device gave exactly what was asked
};

class V4l2Capture {
 public:
  V4l2Capture(hal::VideoDevice& device, const hal::Clock& clock, std::string path)
      : dev_(device), clock_(clock), path_(std::move(path)) {}
  ~V4l2Capture() { close(); }

  core::Result<DeviceInfo> open();
  core::Result<Negotiated> configure(const CaptureRequest& request);
  core::Result<Frame> next(int timeout_ms);
  core::Status release(const Frame& frame);
  void close();

  const CaptureCounters& counters() const { return counters_; }
  CaptureCounters& counters() { return counters_; }
  const Negotiated& negotiated() const { return negotiated_; }
  const std::string& path() const { return path_; }

 private:
  core::Error failure(const char* call, int err) const;
  void unmap_all();

  hal::VideoDevice& dev_;
  const hal::Clock& clock_;
  std::string path_;
  Negotiated negotiated_;
  struct Mapping {
    void* data = nullptr;
    std::size_t length = 0;
  };
  std::vector<Mapping> maps_;
  bool streaming_ = false, have_sequence_ = false;
  std::uint32_t last_sequence_ = 0;
  CaptureCounters counters_;
};

}  // namespace lapnav::camera
