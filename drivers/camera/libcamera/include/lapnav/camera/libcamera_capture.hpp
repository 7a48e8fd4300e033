#pragma once
// The libcamera backend, for a camera on the embedded board: camera enumeration,
// stream configuration (role VideoRecording), the request/buffer cycle and timestamps from
// request metadata, behind the same FrameSource as V4L2. Untested on hardware: no camera
// reaches our machines. What is tested is libcamera_mapping.hpp and the manager's answers.
//
// libcamera completes requests on its own thread; completions wait in a queue that next()
// takes them from, so the loop keeps its own pace, and release() queues the request again.
#include <libcamera/camera.h>
#include <libcamera/camera_manager.h>
#include <libcamera/framebuffer_allocator.h>
#include <libcamera/request.h>

#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>

#include "lapnav/camera/frame_source.hpp"
#include "lapnav/camera/libcamera_mapping.hpp"
#include "lapnav/hal/clock.hpp"

namespace lapnav::camera {

// libcamera allows one CameraManager per process; this starts it once, quietly (libcamera's
// own log keeps only its errors, on stderr), and hands it to every capture.
core::Result<libcamera::CameraManager*> libcamera_manager();

class LibcameraCapture final : public FrameSource {
 public:
  // `name` is "libcamera" (the first camera) or "libcamera:ID".
  LibcameraCapture(const hal::Clock& clock, std::string name) : clock_(clock), name_(std::move(name)) {}
  ~LibcameraCapture() override { close(); }

  core::Result<DeviceInfo> open() override;
  core::Result<Negotiated> configure(const CaptureRequest& request) override;
  core::Result<Frame> next(int timeout_ms) override;
  core::Status release(const Frame& frame) override;
  void close() override;
  const std::string& name() const override { return name_; }

 private:
  void on_request_completed(libcamera::Request* request);
  void on_disconnected();

  const hal::Clock& clock_;
  std::string name_;
  std::shared_ptr<libcamera::Camera> camera_;
  std::unique_ptr<libcamera::CameraConfiguration> config_;
  std::unique_ptr<libcamera::FrameBufferAllocator> allocator_;
  std::vector<std::unique_ptr<libcamera::Request>> requests_;  // index = Frame::buffer
  std::vector<MappedFrameBuffer> memory_;
  Negotiated negotiated_;
  bool started_ = false;
  SequenceGaps gaps_;

  std::mutex mutex_;  // guards what libcamera's thread hands over
  std::condition_variable completed_cv_;
  std::deque<libcamera::Request*> completed_;
  bool disconnected_ = false;
};

// Every camera libcamera finds, with its modes (for `lapnav capture --list`).
core::Result<std::vector<std::pair<std::string, DeviceInfo>>> list_libcamera_cameras();

}  // namespace lapnav::camera
