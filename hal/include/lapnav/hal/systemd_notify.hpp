#pragma once
// The service manager's notification protocol (sd_notify(3)), written out: datagrams such as
// "READY=1" or "WATCHDOG=1" to the unix socket named by $NOTIFY_SOCKET (a path, or '@' for the
// abstract namespace). config/systemd/lapnav.service runs the unit as Type=notify with a
// watchdog: `lapnav run` says READY=1 once its loop runs and pings from the render loop, so a
// loop that stops is restarted. Without $NOTIFY_SOCKET (a shell, a test) it does nothing.
#include <cstdint>
#include <string>
#include <string_view>

namespace lapnav::hal {

class ServiceNotifier {
 public:
  ServiceNotifier();  // reads $NOTIFY_SOCKET and $WATCHDOG_USEC
  ~ServiceNotifier();
  ServiceNotifier(const ServiceNotifier&) = delete;
  ServiceNotifier& operator=(const ServiceNotifier&) = delete;

  bool active() const { return fd_ >= 0; }
  // Sends one state ("READY=1", "STATUS=...", "STOPPING=1"); false if it could not.
  bool notify(std::string_view state);
  // Pings the watchdog when half its interval has passed since the last ping; cheap otherwise.
  void keep_alive(std::int64_t now_ns);
  std::int64_t watchdog_interval_ns() const { return watchdog_ns_; }  // 0: no watchdog

 private:
  int fd_ = -1;
  std::string address_;  // sun_path, with a leading NUL for the abstract namespace
  std::int64_t watchdog_ns_ = 0, last_ping_ns_ = 0;
};

}  // namespace lapnav::hal
