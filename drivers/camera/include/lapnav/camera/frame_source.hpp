#pragma once
// What every camera backend offers the loop: V4L2 (v4l2_capture.hpp) and libcamera
// (libcamera_capture.hpp) behind one interface, so CaptureSupervisor, `lapnav capture` and
// the renderer never know which one delivers. Formats are V4L2 four-character codes
// throughout; a backend with other names translates at its edge.
#include <linux/videodev2.h>

#include <string>
#include <vector>

#include "lapnav/camera/frame.hpp"
#include "lapnav/core/result.hpp"

namespace lapnav::camera {

struct DeviceMode {
  std::uint32_t fourcc, width, height;
  std::vector<double> fps;  // the rates offered; a backend that offers a range lists its ends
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

// "asked for YUYV 1920x1080 at 60 fps, the device gives YUYV 1280x720 at 30 fps", or empty
// when format, size and rate (to 0.01 fps) are what was asked.
std::string describe_adjustment(const CaptureRequest& asked, const Negotiated& given);

// Frames lost, from the device's frame counter: a gap of k sequence numbers is k - 1 lost
// frames. Serial arithmetic, so a counter that wraps is not a loss of 4 billion frames; a
// counter that steps back (a device restarted) starts over.
class SequenceGaps {
 public:
  void restart() { have_ = false; }
  std::uint32_t lost_before(std::uint32_t sequence) {
    const std::uint32_t step = sequence - last_;
    const bool forward = have_ && step != 0 && step < (1u << 31);
    have_ = true;
    last_ = sequence;
    return forward ? step - 1 : 0;
  }

 private:
  bool have_ = false;
  std::uint32_t last_ = 0;
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual core::Result<DeviceInfo> open() = 0;
  // Asks for a mode; the device's adjustments come back in Negotiated::adjusted.
  virtual core::Result<Negotiated> configure(const CaptureRequest& request) = 0;
  // The next frame within timeout_ms. Device loss is ErrorKind::port_io. With a timeout of 0,
  // a frame already there: none is ErrorKind::timeout, but not counted as one.
  virtual core::Result<Frame> next(int timeout_ms) = 0;
  // Hands the frame's buffer back to the device; the frame's data is invalid afterwards.
  virtual core::Status release(const Frame& frame) = 0;
  virtual void close() = 0;
  virtual const std::string& name() const = 0;
  const CaptureCounters& counters() const { return counters_; }
  CaptureCounters& counters() { return counters_; }

 protected:
  CaptureCounters counters_;
};

}  // namespace lapnav::camera
