#include "lapnav/hal/systemd_notify.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstddef>
#include <cstdlib>
#include <cstring>

namespace lapnav::hal {

ServiceNotifier::ServiceNotifier() {
  const char* socket_name = std::getenv("NOTIFY_SOCKET");
  if (!socket_name || (socket_name[0] != '/' && socket_name[0] != '@') ||
      std::strlen(socket_name) >= sizeof(sockaddr_un::sun_path))
    return;
  address_ = socket_name;
  if (address_[0] == '@') address_[0] = '\0';
  fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (const char* usec = std::getenv("WATCHDOG_USEC")) {
    const long long v = std::atoll(usec);
    if (v > 0) watchdog_ns_ = v * 1000;
  }
}

ServiceNotifier::~ServiceNotifier() {
  if (fd_ >= 0) ::close(fd_);
}

bool ServiceNotifier::notify(std::string_view state) {
  if (fd_ < 0) return false;
  sockaddr_un to{};
  to.sun_family = AF_UNIX;
  std::memcpy(to.sun_path, address_.data(), address_.size());
  const auto length = static_cast<socklen_t>(sizeof(sa_family_t) + address_.size());
  // Never blocks the loop: a manager that does not read (a full queue) loses the message.
  return ::sendto(fd_, state.data(), state.size(), MSG_NOSIGNAL | MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&to),
                  length) == static_cast<ssize_t>(state.size());
}

void ServiceNotifier::keep_alive(std::int64_t now_ns) {
  if (watchdog_ns_ == 0 || now_ns - last_ping_ns_ < watchdog_ns_ / 2) return;
  last_ping_ns_ = now_ns;
  notify("WATCHDOG=1");
}

}  // namespace lapnav::hal
