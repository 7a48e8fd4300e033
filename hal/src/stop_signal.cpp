#include "lapnav/hal/stop_signal.hpp"

#include <atomic>
#include <csignal>

namespace lapnav::hal {
namespace {

std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "set from a signal handler");
void on_signal(int) { g_stop.store(true); }

}  // namespace

void install_stop_handlers() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}

bool stop_requested() { return g_stop.load(); }

}  // namespace lapnav::hal
