#pragma once
// Programming errors (docs/architecture.md "Errors"): a condition the code's own callers must
// keep, never one a file, a device or a person can break. Checked in every build, release too:
// a unit that finds its own invariant broken says where on stderr and aborts (systemd restarts
// it) rather than go on drawing from a broken state. Bad input is never checked this way: it
// gets a core::Error naming what was wrong.
#include <string_view>

#define LAPNAV_CHECK(condition, message)                                                       \
  do {                                                                                         \
    if (!(condition)) ::lapnav::core::check_failed(#condition, (message), __FILE__, __LINE__); \
  } while (false)

namespace lapnav::core {

[[noreturn]] void check_failed(std::string_view condition, std::string_view message, const char* file, int line);

}  // namespace lapnav::core
