#include "lapnav/camera/libcamera_capture.hpp"

#include <libcamera/control_ids.h>
#include <libcamera/logging.h>
#include <libcamera/property_ids.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <iostream>

namespace lapnav::camera {
namespace {

const libcamera::StreamRoles kRoles{libcamera::StreamRole::VideoRecording};

// FrameDurationLimits (min, max) in µs, where the camera reports them.
std::optional<std::pair<std::int64_t, std::int64_t>> duration_limits(const libcamera::Camera& camera) {
  const auto& controls = camera.controls();
  const auto it = controls.find(&libcamera::controls::FrameDurationLimits);
  if (it == controls.end()) return std::nullopt;
  return std::pair{it->second.min().get<std::int64_t>(), it->second.max().get<std::int64_t>()};
}

DeviceInfo device_info(libcamera::Camera& camera) {
  DeviceInfo info{
      "libcamera", camera.properties().get(libcamera::properties::Model).value_or(camera.id()), camera.id(), {}};
  std::vector<double> fps;
  if (const auto limits = duration_limits(camera); limits && limits->first > 0 && limits->second > 0)
    fps = {1e6 / static_cast<double>(limits->second), 1e6 / static_cast<double>(limits->first)};
  const auto config = camera.generateConfiguration(kRoles);
  if (!config || config->empty()) return info;
  const libcamera::StreamFormats& formats = config->at(0).formats();
  for (const auto& format : formats.pixelformats()) {
    const auto fourcc = v4l2_code(format);
    if (!fourcc) continue;  // a format lapnav does not read is not offered
    for (const auto& size : formats.sizes(format)) info.modes.push_back({*fourcc, size.width, size.height, fps});
  }
  return info;
}

std::string camera_list(const libcamera::CameraManager& manager) {
  std::string ids;
  for (const auto& c : manager.cameras()) ids += (ids.empty() ? "" : ", ") + c->id();
  return ids.empty() ? "none" : ids;
}

}  // namespace

core::Result<libcamera::CameraManager*> libcamera_manager() {
  static const auto started = []() -> core::Result<libcamera::CameraManager*> {
    // Its INFO and WARN lines (a missing IPA module, its version) are not the user's business;
    // its categories only exist once it runs, so it starts silent and keeps its errors after.
    // LIBCAMERA_LOG_LEVELS, when set, is the user's choice and is left alone.
    const bool quiet = std::getenv("LIBCAMERA_LOG_LEVELS") == nullptr;
    if (quiet) libcamera::logSetTarget(libcamera::LoggingTargetNone);
    static libcamera::CameraManager manager;
    const int r = manager.start();
    if (quiet) {
      libcamera::logSetLevel("*", "ERROR");
      libcamera::logSetStream(&std::cerr);
    }
    if (r < 0)
      return core::Error{core::ErrorKind::port_io,
                         std::string("libcamera: the camera manager did not start: ") + std::strerror(-r)};
    return &manager;
  }();
  return started;
}

core::Result<DeviceInfo> LibcameraCapture::open() {
  close();
  auto manager = libcamera_manager();
  if (!manager) return manager.error();
  libcamera::CameraManager& m = *manager.value();
  const std::string prefix = "libcamera:";
  if (name_ == "libcamera") {
    if (m.cameras().empty()) return core::Error{core::ErrorKind::port_not_found, "libcamera finds no camera"};
    camera_ = m.cameras().front();
  } else if (name_.rfind(prefix, 0) == 0) {
    camera_ = m.get(name_.substr(prefix.size()));
    if (!camera_)
      return core::Error{core::ErrorKind::port_not_found, "libcamera has no camera '" + name_.substr(prefix.size()) +
                                                              "' (cameras: " + camera_list(m) + ")"};
  } else {
    return core::invalid(name_ + ": expected libcamera or libcamera:CAMERA_ID");
  }
  if (camera_->acquire() < 0) {
    camera_.reset();
    return core::Error{core::ErrorKind::port_busy, name_ + ": the camera is in use by another process"};
  }
  camera_->requestCompleted.connect(this, &LibcameraCapture::on_request_completed);
  camera_->disconnected.connect(this, &LibcameraCapture::on_disconnected);
  return device_info(*camera_);
}

core::Result<Negotiated> LibcameraCapture::configure(const CaptureRequest& request) {
  if (!camera_) return core::invalid(name_ + ": not open");
  config_ = camera_->generateConfiguration(kRoles);
  if (!config_ || config_->empty())
    return core::Error{core::ErrorKind::unsupported, name_ + ": the camera offers no video stream"};
  libcamera::StreamConfiguration& stream = config_->at(0);
  if (auto s = apply_request(request, stream); !s) return s.error();
  const auto limits = duration_limits(*camera_);
  const std::int64_t duration = frame_duration_us(request.fps, limits);
  auto n = negotiated_from(request, stream, config_->validate(), duration);
  if (!n) return n.error();
  if (const int r = camera_->configure(config_.get()); r < 0)
    return core::Error{core::ErrorKind::unsupported, name_ + ": configuring the camera failed: " + std::strerror(-r)};
  allocator_ = std::make_unique<libcamera::FrameBufferAllocator>(camera_);
  if (const int r = allocator_->allocate(stream.stream()); r < 0)
    return core::Error{core::ErrorKind::port_io, name_ + ": allocating frame buffers failed: " + std::strerror(-r)};
  const auto& buffers = allocator_->buffers(stream.stream());
  for (std::size_t i = 0; i < buffers.size(); ++i) {
    auto memory = MappedFrameBuffer::map(*buffers[i]);
    if (!memory) return memory.error();
    memory_.push_back(std::move(memory.value()));
    requests_.push_back(camera_->createRequest(i));
    if (!requests_.back() || requests_.back()->addBuffer(stream.stream(), buffers[i].get()) < 0)
      return core::Error{core::ErrorKind::port_io, name_ + ": cannot make a capture request"};
  }
  n.value().buffers = static_cast<std::uint32_t>(buffers.size());
  libcamera::ControlList controls(camera_->controls());
  if (limits)
    controls.set(libcamera::controls::FrameDurationLimits,
                 libcamera::Span<const std::int64_t, 2>({duration, duration}));
  if (const int r = camera_->start(&controls); r < 0)
    return core::Error{core::ErrorKind::port_io, name_ + ": starting the camera failed: " + std::strerror(-r)};
  started_ = true;
  for (auto& r : requests_)
    if (camera_->queueRequest(r.get()) < 0)
      return core::Error{core::ErrorKind::port_io, name_ + ": cannot queue a request"};
  gaps_.restart();
  negotiated_ = n.value();
  return n;
}

core::Result<Frame> LibcameraCapture::next(int timeout_ms) {
  if (!started_) return core::invalid(name_ + ": not streaming");
  libcamera::Request* request = nullptr;
  {
    std::unique_lock lock(mutex_);
    completed_cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                           [&] { return !completed_.empty() || disconnected_; });
    if (disconnected_)
      return core::Error{core::ErrorKind::port_io, name_ + ": the camera is gone: unplugged or powered off"};
    if (completed_.empty()) {
      counters_.timeouts += timeout_ms > 0;
      return core::Error{core::ErrorKind::timeout, name_ + ": no frame within " + std::to_string(timeout_ms) + " ms"};
    }
    request = completed_.front();
    completed_.pop_front();
  }
  const libcamera::FrameBuffer* buffer = request->buffers().begin()->second;
  const libcamera::FrameMetadata& meta = buffer->metadata();
  const auto index = static_cast<std::uint32_t>(request->cookie());
  if (meta.status != libcamera::FrameMetadata::FrameSuccess) {
    (void)release(Frame{.buffer = index});
    return core::Error{core::ErrorKind::protocol, name_ + ": the camera failed frame " + std::to_string(meta.sequence)};
  }
  Completion c{.buffer_index = index,
               .sequence = meta.sequence,
               .buffer_timestamp_ns = meta.timestamp,
               .sensor_timestamp_ns = request->metadata().get(libcamera::controls::SensorTimestamp),
               .t_dequeued_ns = clock_.now_ns()};
  for (const auto& plane : meta.planes()) c.bytes_used += plane.bytesused;
  auto frame = frame_from_completion(negotiated_, c, memory_.at(index));
  if (!frame) {
    (void)release(Frame{.buffer = index});
    return frame.error();
  }
  counters_.dropped += gaps_.lost_before(meta.sequence);
  ++counters_.frames;
  return frame;
}

core::Status LibcameraCapture::release(const Frame& frame) {
  if (!started_ || frame.buffer >= requests_.size())
    return core::invalid(name_ + ": release of a frame this capture did not hand out");
  libcamera::Request& r = *requests_[frame.buffer];
  r.reuse(libcamera::Request::ReuseBuffers);
  if (const int e = camera_->queueRequest(&r); e < 0)
    return core::Error{e == -ENODEV ? core::ErrorKind::port_io : core::ErrorKind::protocol,
                       name_ + ": queueing a request failed: " + std::strerror(-e)};
  return {};
}

void LibcameraCapture::on_request_completed(libcamera::Request* request) {
  if (request->status() == libcamera::Request::RequestCancelled) return;  // stop() cancels what is queued
  {
    std::lock_guard lock(mutex_);
    completed_.push_back(request);
  }
  completed_cv_.notify_one();
}

void LibcameraCapture::on_disconnected() {
  {
    std::lock_guard lock(mutex_);
    disconnected_ = true;
  }
  completed_cv_.notify_one();
}

void LibcameraCapture::close() {
  if (!camera_) return;
  if (started_) (void)camera_->stop();
  started_ = false;
  camera_->requestCompleted.disconnect(this);
  camera_->disconnected.disconnect(this);
  {
    std::lock_guard lock(mutex_);
    completed_.clear();
    disconnected_ = false;
  }
  requests_.clear();
  memory_.clear();
  allocator_.reset();
  config_.reset();
  (void)camera_->release();
  camera_.reset();
}

core::Result<std::vector<std::pair<std::string, DeviceInfo>>> list_libcamera_cameras() {
  auto manager = libcamera_manager();
  if (!manager) return manager.error();
  std::vector<std::pair<std::string, DeviceInfo>> out;
  for (const auto& camera : manager.value()->cameras())
    out.emplace_back("libcamera:" + camera->id(), device_info(*camera));
  return out;
}

}  // namespace lapnav::camera
