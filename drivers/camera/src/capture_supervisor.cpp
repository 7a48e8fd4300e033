#include "lapnav/camera/capture_supervisor.hpp"

namespace lapnav::camera {

core::Result<Negotiated> CaptureSupervisor::connect() {
  auto info = capture_.open();
  if (!info) return info.error();
  auto n = capture_.configure(request_);
  if (!n) capture_.close();
  return n;
}

std::optional<Frame> CaptureSupervisor::next(int timeout_ms) {
  if (reconnecting_) {
    if (!backoff_.due(clock_.now_ns())) {
      clock_.sleep_until_ns(std::min(backoff_.next_attempt_ns, clock_.now_ns() + timeout_ms * hal::kNsPerMs));
      return std::nullopt;
    }
    if (auto n = connect(); !n) {
      last_error_ = n.error();
      backoff_.failed(clock_.now_ns());
      return std::nullopt;
    }
    reconnecting_ = false;
    ++capture_.counters().reconnects;
  }
  auto f = capture_.next(timeout_ms);
  if (f) return f.value();
  if (timeout_ms == 0 && f.error().kind == core::ErrorKind::timeout) return std::nullopt;  // none there: no error
  last_error_ = f.error();
  if (f.error().kind == core::ErrorKind::port_io) {
    ++capture_.counters().device_losses;
    capture_.close();
    reconnecting_ = true;
    backoff_.start(clock_.now_ns());
  }
  return std::nullopt;
}

}  // namespace lapnav::camera
