#pragma once
// V4L2 capture over the hal::VideoDevice seam, identical on the kernel and on the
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
#include <string>
#include <vector>

#include "lapnav/camera/frame_source.hpp"
#include "lapnav/hal/clock.hpp"
#include "lapnav/hal/video_device.hpp"

namespace lapnav::camera {

class V4l2Capture final : public FrameSource {
 public:
  V4l2Capture(hal::VideoDevice& device, const hal::Clock& clock, std::string path)
      : dev_(device), clock_(clock), path_(std::move(path)) {}
  ~V4l2Capture() override { close(); }

  core::Result<DeviceInfo> open() override;
  core::Result<Negotiated> configure(const CaptureRequest& request) override;
  core::Result<Frame> next(int timeout_ms) override;
  core::Status release(const Frame& frame) override;
  void close() override;
  const std::string& name() const override { return path_; }

  const Negotiated& negotiated() const { return negotiated_; }

 private:
  core::Error failure(const char* call, std::error_code err) const;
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
  bool streaming_ = false;
  SequenceGaps gaps_;
};

}  // namespace lapnav::camera
