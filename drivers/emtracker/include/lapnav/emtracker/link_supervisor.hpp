#pragma once
// Keeps a tracker running: counts bad replies, declares the link lost after a port error or
// a run of failed reads, and reconnects with exponential back-off while the caller's loop
// goes on (docs/architecture.md "Safety rules": cable pull -> reconnect with back-off).
#include <climits>
#include <cstdint>
#include <optional>
#include <span>

#include "lapnav/core/time/backoff.hpp"
#include "lapnav/emtracker/tracker.hpp"
#include "lapnav/hal/clock.hpp"

namespace lapnav::emtracker {

struct ReconnectPolicy {
  std::int64_t initial_backoff_ns = 100 * hal::kNsPerMs;
  std::int64_t max_backoff_ns = 5 * hal::kNsPerS;
  int failed_reads_before_reconnect = 10;
};

class LinkSupervisor {
 public:
  enum class State { idle, tracking, reconnecting };

  LinkSupervisor(Tracker& tracker, const hal::Clock& clock, ReconnectPolicy policy = {})
      : tracker_(tracker), clock_(clock), policy_(policy), backoff_{policy.initial_backoff_ns, policy.max_backoff_ns} {}

  // First connection: errors are returned as they are (a clear sentence for the user).
  core::Status connect();
  // One read; never blocks longer than one reply timeout or one reconnect attempt.
  std::size_t poll(std::span<core::ToolSample> out);
  void shutdown();

  State state() const { return state_; }
  // The last failure: a rejected read, a lost link or a failed reconnect.
  const std::optional<core::Error>& last_error() const { return last_error_; }
  const LinkCounters& counters() const { return tracker_.counters(); }
  // The last poll's reply held the frame before it again (poll_schedule.hpp polls again soon).
  bool repeated_frame() const { return repeated_frame_; }

 private:
  void lose_link(const core::Error& why);
  Tracker& tracker_;
  const hal::Clock& clock_;
  ReconnectPolicy policy_;
  State state_ = State::idle;
  int failed_reads_ = 0;
  bool repeated_frame_ = false;
  core::Backoff backoff_;
  std::int64_t last_warning_ns_ = INT64_MIN / 2;
  std::optional<core::Error> last_error_;
};

}  // namespace lapnav::emtracker
