#include "lapnav/igtl/igtl_tracker.hpp"

#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <charconv>
#include <cstring>

namespace lapnav::igtl {
core::Result<IgtlTrackerConfig> parse_igtl_uri(std::string_view uri) {
  const auto bad = [&](const std::string& why) {
    std::string m = "'";
    m.append(uri).append("': ").append(why);
    return core::invalid(m);
  };
  constexpr std::string_view scheme = "igtl://";
  if (!uri.starts_with(scheme)) return bad("an OpenIGTLink tracker is igtl://HOST:PORT?transform=NAME,...");
  std::string_view rest = uri.substr(scheme.size()), query;
  if (const auto q = rest.find('?'); q != std::string_view::npos) query = rest.substr(q + 1), rest = rest.substr(0, q);
  IgtlTrackerConfig c;
  const auto colon = rest.rfind(':');
  if (colon == std::string_view::npos || colon == 0) return bad("expected HOST:PORT after igtl://");
  c.host = rest.substr(0, colon);
  const std::string_view port = rest.substr(colon + 1);
  const auto r = std::from_chars(port.data(), port.data() + port.size(), c.port);
  if (r.ec != std::errc{} || r.ptr != port.data() + port.size() || c.port < 1 || c.port > 65535)
    return bad("port '" + std::string(port) + "' is not a TCP port (1 to 65535)");
  while (!query.empty()) {
    const auto amp = query.find('&');
    const std::string_view item = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
    if (!item.starts_with("transform=")) return bad("unknown parameter '" + std::string(item) + "' (transform=)");
    std::string_view names = item.substr(10);
    while (!names.empty()) {
      const auto comma = names.find(',');
      const std::string_view name = names.substr(0, comma);
      names = comma == std::string_view::npos ? std::string_view{} : names.substr(comma + 1);
      if (name.empty() || name.size() > 20) return bad("transform '" + std::string(name) + "' is not 1 to 20 letters");
      if (tool_name(name).size() > 11)
        return bad("transform '" + std::string(name) + "': its tool name '" + tool_name(name) +
                   "' is longer than a tool's 11 letters");
      c.transforms.emplace_back(name);
    }
  }
  if (c.transforms.empty()) return bad("name the transforms to take: ?transform=StylusToTracker,...");
  return c;
}

IgtlTracker::IgtlTracker(IgtlTrackerConfig config, const hal::Clock& clock)
    : config_(std::move(config)),
      clock_(clock),
      where_("igtl://" + config_.host + ":" + std::to_string(config_.port)),
      stream_(config_.transforms) {}

IgtlTracker::~IgtlTracker() { stop(); }

core::Status IgtlTracker::open() {
  stop();
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (const int e = getaddrinfo(config_.host.c_str(), std::to_string(config_.port).c_str(), &hints, &found); e != 0)
    return core::Error{core::ErrorKind::port_not_found, where_ + ": no such host (" + gai_strerror(e) + ")"};
  fd_ = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  const int connected = fd_ < 0 ? -1 : connect(fd_, found->ai_addr, found->ai_addrlen);
  freeaddrinfo(found);
  int error = connected == 0 ? 0 : errno;
  if (connected != 0 && error == EINPROGRESS) {
    pollfd p{fd_, POLLOUT, 0};
    const int ready = poll(&p, 1, static_cast<int>(config_.connect_timeout_ns / hal::kNsPerMs));
    socklen_t len = sizeof error;
    if (ready <= 0)
      error = ETIMEDOUT;
    else
      getsockopt(fd_, SOL_SOCKET, SO_ERROR, &error, &len);
  }
  if (error != 0) {
    stop();
    return core::Error{error == ECONNREFUSED ? core::ErrorKind::no_answer : core::ErrorKind::port_io,
                       where_ + ": cannot connect (" + std::strerror(error) + "): is the OpenIGTLink server running?"};
  }
  const int yes = 1;
  setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
  stream_.restart();  // a new connection may be a new server
  return {};
}

void IgtlTracker::stop() {
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
}

core::Result<std::size_t> IgtlTracker::read(std::span<core::ToolSample> out) {
  if (fd_ < 0) return core::Error{core::ErrorKind::port_io, where_ + ": not connected"};
  // Messages already here (a read that filled `out`) are taken without waiting for more bytes.
  pollfd p{fd_, POLLIN, 0};
  if (poll(&p, 1, stream_.pending() ? 0 : static_cast<int>(config_.read_wait_ns / hal::kNsPerMs)) > 0) {
    std::array<std::uint8_t, 16384> buf;
    const ssize_t got = recv(fd_, buf.data(), buf.size(), MSG_DONTWAIT);
    if (got == 0) return core::Error{core::ErrorKind::port_io, where_ + ": the server closed the connection"};
    if (got < 0 && errno != EAGAIN && errno != EINTR) {
      const std::string why = errno == ECONNRESET ? "the server closed the connection (reset)" : std::strerror(errno);
      return core::Error{core::ErrorKind::port_io, where_ + ": " + why};
    }
    if (got > 0) stream_.add(std::span(buf.data(), static_cast<std::size_t>(got)), clock_.now_ns());
  }
  auto n = stream_.take(out, counters_);
  if (!n) return core::Error{n.error().kind, where_ + ": " + n.error().message};
  return n;
}

}  // namespace lapnav::igtl
