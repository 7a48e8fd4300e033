#pragma once
// Exponential back-off between reconnect attempts (docs/architecture.md "Safety rules": cable pull ->
// reconnect with back-off). One implementation for every device supervisor.
#include <algorithm>
#include <cstdint>

namespace lapnav::core {

struct Backoff {
  std::int64_t initial_ns;
  std::int64_t max_ns;
  std::int64_t current_ns = 0;
  std::int64_t next_attempt_ns = 0;

  void start(std::int64_t now_ns) {
    current_ns = initial_ns;
    next_attempt_ns = now_ns + current_ns;
  }
  void failed(std::int64_t now_ns) {
    current_ns = std::min(current_ns * 2, max_ns);
    next_attempt_ns = now_ns + current_ns;
  }
  bool due(std::int64_t now_ns) const { return now_ns >= next_attempt_ns; }
};

}  // namespace lapnav::core
