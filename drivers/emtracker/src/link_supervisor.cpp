#include "lapnav/emtracker/link_supervisor.hpp"

#include <spdlog/spdlog.h>

namespace lapnav::emtracker {

core::Status LinkSupervisor::connect() {
  if (auto s = tracker_.open(); !s) return s;
  if (auto s = tracker_.start(); !s) {
    tracker_.stop();
    return s;
  }
  state_ = State::tracking;
  failed_reads_ = 0;
  return {};
}

void LinkSupervisor::lose_link(const core::Error& why) {
  spdlog::warn("{}: link lost ({}); reconnecting", tracker_.protocol(), why.message);
  last_error_ = why;
  tracker_.stop();
  state_ = State::reconnecting;
  backoff_.start(clock_.now_ns());
}

std::size_t LinkSupervisor::poll(std::span<core::ToolSample> out) {
  repeated_frame_ = false;
  if (state_ == State::reconnecting) {
    if (!backoff_.due(clock_.now_ns())) return 0;
    if (auto s = connect(); !s) {
      tracker_.stop();
      last_error_ = s.error();
      backoff_.failed(clock_.now_ns());
      spdlog::debug("{}: reconnect failed ({}); next try in {} ms", tracker_.protocol(), s.error().message,
                    backoff_.current_ns / hal::kNsPerMs);
      return 0;
    }
    spdlog::info("{}: reconnected", tracker_.protocol());
    tracker_.counters().reconnects++;
    return 0;
  }
  if (state_ != State::tracking) return 0;
  const std::uint64_t repeats = tracker_.counters().duplicates;
  auto r = tracker_.read(out);
  if (r) {
    failed_reads_ = 0;
    repeated_frame_ = tracker_.counters().duplicates != repeats;
    return r.value();
  }
  last_error_ = r.error();
  // A device error names its code and meaning; say so, but at most once a second.
  const std::int64_t now = clock_.now_ns();
  if (r.error().kind == core::ErrorKind::device_error && now - last_warning_ns_ >= hal::kNsPerS) {
    spdlog::warn("{}: {}", tracker_.protocol(), r.error().message);
    last_warning_ns_ = now;
  }
  if (r.error().kind == core::ErrorKind::port_io) {
    tracker_.counters().link_losses++;
    lose_link(r.error());
  } else if (++failed_reads_ >= policy_.failed_reads_before_reconnect) {
    tracker_.counters().link_losses++;
    lose_link(core::Error{r.error().kind,
                          std::to_string(failed_reads_) + " failed reads in a row, last: " + r.error().message});
  }
  return 0;
}

void LinkSupervisor::shutdown() {
  if (state_ != State::idle) tracker_.stop();
  state_ = State::idle;
}

}  // namespace lapnav::emtracker
