#include "lapnav/igtl/server.hpp"

#include <arpa/inet.h>
#include <igtl_header.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <spdlog/spdlog.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "lapnav/camera/convert.hpp"
#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/core/pipeline/spsc_queue.hpp"
#include "lapnav/igtl/request_reader.hpp"
#include "lapnav/igtl/wall_clock.hpp"

namespace lapnav::igtl {
namespace {

constexpr std::size_t kNoteQueue = 4096;  // the unit's news between two server wakes
constexpr std::int64_t kIdleWakeNs = 50 * hal::kNsPerMs;
// What the unit sends: the answer to GET_CAPABIL.
constexpr std::array<const char*, 8> kSentTypes{"TRANSFORM", "STATUS",    "STRING", "TDATA",
                                                "POLYDATA",  "RTS_TDATA", "IMAGE",  "CAPABILITY"};

std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * hal::kNsPerS + ts.tv_nsec;
}

std::string errno_text(const char* what) { return std::string(what) + ": " + std::strerror(errno); }

// One piece of the unit's news, fixed in size: the unit's threads allocate nothing for it.
struct Note {
  enum class Kind : std::uint8_t { pose, invalid, text } kind = Kind::pose;
  StatusCode code = StatusCode::ok;
  std::array<char, 24> name{};
  std::array<char, 96> text{};
  core::Pose pose;
  std::int64_t t_ns = 0;
};

template <std::size_t N>
void copy_text(std::array<char, N>& out, std::string_view in) {
  const std::size_t n = std::min(in.size(), N - 1);
  std::copy_n(in.begin(), n, out.begin());
  out[n] = '\0';
}

// A tool's newest news, kept for the clients that connect later and for their GET_ requests.
struct ToolEntry {
  bool valid = false;
  core::Pose pose;
  std::int64_t t_ns = 0;
  StatusCode code = StatusCode::not_found;
  std::string why;
  bool sent_status = false;  // a STATUS for the current validity went out
};

struct Client {
  int fd = -1;
  std::string peer;
  std::thread sender;
  std::mutex mutex;
  std::condition_variable wake;
  std::deque<SharedPacked> queue;  // under mutex
  std::size_t queued_bytes = 0;    // under mutex
  SharedPacked queued_image;       // under mutex: the IMAGE last queued (perhaps sent since)
  bool closing = false;            // under mutex
  std::atomic<bool> gone{false};   // the sender stopped: stalled, or the peer went
  // The server thread's alone.
  RequestReader requests;
  std::optional<std::int64_t> tdata_interval_ns;  // TDATA on, at this interval
  std::int64_t next_tdata_ns = 0;
};

}  // namespace

struct Server::State {
  State(const ServerConfig& c, const hal::Clock& unit_clock) : config(c), clock(unit_clock), wall(unit_clock) {}
  ~State() { stop(); }

  const ServerConfig config;
  const hal::Clock& clock;
  const WallClockMap wall;
  int listen_fd = -1, wake_fd = -1, bound_port = 0;
  std::thread thread;
  std::atomic<bool> stopping{false};

  core::SpscQueue<Note> tracker_notes{kNoteQueue}, render_notes{kNoteQueue};
  std::atomic<std::uint64_t> notes_lost{0};

  // The camera thread's frame for the next IMAGE, handed over under image_mutex (try_lock only
  // on the camera's side: it never waits) to the image thread, which converts and packs it on
  // its own so that a large image does not hold up the poses.
  std::thread image_thread;
  std::mutex image_mutex;
  std::condition_variable image_wake;
  VideoForImages video;
  std::vector<std::uint8_t> frame_bytes;
  camera::Frame frame;
  bool frame_fresh = false;
  std::int64_t last_image_t_ns = INT64_MIN / 2, image_period_ns = 0;
  std::vector<std::uint8_t> rgb, undistorted, grey;  // the image thread's
  cv::Mat map_x, map_y;                              // the undistortion, when asked for
  std::mutex packed_mutex;
  SharedPacked packed_image;  // the newest IMAGE for the server thread to send

  std::mutex meshes_mutex;
  std::map<std::string, SharedPacked> meshes;  // POLYDATA by name

  // The server thread's.
  std::vector<std::unique_ptr<Client>> clients;
  std::map<std::string, ToolEntry> tools;
  std::map<std::string, std::string> texts;
  bool new_poses = false;

  mutable std::mutex counters_mutex;
  ServerCounters counters;
  std::atomic<int> client_count{0};

  core::Status listen();
  void run();
  void stop();
  void tick() const {
    const std::uint64_t one = 1;
    (void)!write(wake_fd, &one, sizeof one);
  }
  void count(std::uint64_t ServerCounters::*field, std::uint64_t n = 1) {
    std::lock_guard lock(counters_mutex);
    counters.*field += n;
  }

  void accept_clients();  // every connection waiting
  bool accept_one();
  void read_client(Client& c, std::int64_t now);
  void answer(Client& c, const Request& r);
  void drop(Client& c, const std::string& why);
  void reap();
  void drain(core::SpscQueue<Note>& queue);
  void take(const Note& n);
  void pack_images();  // the image thread
  void send_image();
  void send_tdata(std::int64_t now);
  void greet(Client& c);
  void to_all(Packed message);
  void to(Client& c, SharedPacked message, bool image = false);
  void sender(Client& c);
  SharedPacked status_of(const std::string& name, const ToolEntry& e) const;
};

core::Status check_config(const ServerConfig& config) {
  in_addr address{};
  if (inet_pton(AF_INET, config.bind.c_str(), &address) != 1)
    return core::invalid("openigtlink.bind '" + config.bind + "' is not an IPv4 address (127.0.0.1, 0.0.0.0, ...)");
  if (address.s_addr == htonl(INADDR_ANY) && !config.allow_remote)
    return core::invalid("openigtlink.bind '" + config.bind +
                         "' listens on every interface, for any computer on the network: write allow_remote: true "
                         "beside it to mean that");
  if (config.port < 0 || config.port > 65535)
    return core::invalid("openigtlink.port " + std::to_string(config.port) + " is not a TCP port (1 to 65535)");
  if (config.max_clients < 1 || config.max_clients > 64)
    return core::invalid("openigtlink.max_clients " + std::to_string(config.max_clients) + " is not from 1 to 64");
  if (config.image_channels != 1 && config.image_channels != 3)
    return core::invalid("openigtlink image channels " + std::to_string(config.image_channels) + " is not 1 or 3");
  return {};
}

core::Status Server::State::listen() {
  wake_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd < 0) return core::invalid(errno_text("OpenIGTLink server: eventfd"));
  listen_fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (listen_fd < 0) return core::invalid(errno_text("OpenIGTLink server: socket"));
  const int yes = 1;
  setsockopt(listen_fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(config.port));
  inet_pton(AF_INET, config.bind.c_str(), &a.sin_addr);
  const std::string where = config.bind + ":" + std::to_string(config.port);
  if (bind(listen_fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
    return core::invalid(errno_text(("OpenIGTLink server: cannot listen on " + where).c_str()));
  if (::listen(listen_fd, SOMAXCONN) != 0)
    return core::invalid(errno_text(("OpenIGTLink server: listen on " + where).c_str()));
  socklen_t len = sizeof a;
  getsockname(listen_fd, reinterpret_cast<sockaddr*>(&a), &len);
  bound_port = ntohs(a.sin_port);
  return {};
}

void Server::State::stop() {
  {
    std::lock_guard lock(image_mutex);
    stopping = true;
  }
  image_wake.notify_all();
  if (image_thread.joinable()) image_thread.join();
  if (thread.joinable()) {
    tick();
    thread.join();
  }
  for (auto& c : clients) drop(*c, "");
  reap();
  if (listen_fd >= 0) close(listen_fd);
  if (wake_fd >= 0) close(wake_fd);
  listen_fd = wake_fd = -1;
}

void Server::State::run() {
  std::vector<pollfd> fds;
  while (!stopping.load(std::memory_order_relaxed)) {
    fds.clear();
    fds.push_back({wake_fd, POLLIN, 0});
    fds.push_back({listen_fd, POLLIN, 0});
    for (auto& c : clients) fds.push_back({c->fd, POLLIN, 0});
    std::int64_t now = monotonic_ns(), wake_at = now + kIdleWakeNs;
    for (auto& c : clients)
      if (c->tdata_interval_ns && new_poses) wake_at = std::min(wake_at, c->next_tdata_ns);
    const int timeout_ms = static_cast<int>(std::max<std::int64_t>(0, (wake_at - now + 999'999) / hal::kNsPerMs));
    if (poll(fds.data(), fds.size(), timeout_ms) < 0 && errno != EINTR) {
      spdlog::error("{}", errno_text("OpenIGTLink server: poll"));
      return;
    }
    if (fds[0].revents & POLLIN) {
      std::uint64_t ticks = 0;
      (void)!read(wake_fd, &ticks, sizeof ticks);
    }
    drain(tracker_notes);
    drain(render_notes);
    send_image();
    now = monotonic_ns();
    for (std::size_t k = 0; k < clients.size(); ++k)
      if (fds.size() > k + 2 && fds[k + 2].revents) read_client(*clients[k], now);
    for (auto& c : clients)
      if (const auto since = c->requests.partial_since_ns();
          !c->gone && since && now - *since > config.stall_timeout_ns)
        drop(*c, "part of a message (" + std::to_string(c->requests.held()) + " bytes) and nothing more for " +
                     std::to_string(config.stall_timeout_ns / hal::kNsPerMs) + " ms");
    send_tdata(now);
    reap();
    if (fds[1].revents & POLLIN) accept_clients();
  }
}

void Server::State::accept_clients() {
  while (accept_one()) {
  }
}

bool Server::State::accept_one() {
  sockaddr_in a{};
  socklen_t len = sizeof a;
  const int fd = accept4(listen_fd, reinterpret_cast<sockaddr*>(&a), &len, SOCK_CLOEXEC);
  if (fd < 0) return false;
  char ip[INET_ADDRSTRLEN] = "?";
  inet_ntop(AF_INET, &a.sin_addr, ip, sizeof ip);
  const std::string peer = std::string(ip) + ":" + std::to_string(ntohs(a.sin_port));
  const auto live = std::count_if(clients.begin(), clients.end(), [](const auto& c) { return !c->gone; });
  if (live >= config.max_clients) {
    spdlog::warn("OpenIGTLink: refused {}: {} clients are connected, the most openigtlink.max_clients allows", peer,
                 live);
    close(fd);
    count(&ServerCounters::refused);
    return true;
  }
  const int yes = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);  // a pose is one small message: no coalescing
  timeval tv{static_cast<time_t>(config.stall_timeout_ns / hal::kNsPerS),
             static_cast<suseconds_t>(config.stall_timeout_ns % hal::kNsPerS / 1000)};
  setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  auto c = std::make_unique<Client>();
  c->fd = fd;
  c->peer = peer;
  Client& ref = *c;
  clients.push_back(std::move(c));
  client_count = static_cast<int>(clients.size());
  count(&ServerCounters::accepted);
  spdlog::info("OpenIGTLink: {} connected", peer);
  ref.sender = std::thread([this, &ref] { sender(ref); });
  greet(ref);
  return true;
}

void Server::State::sender(Client& c) {
  while (true) {
    SharedPacked m;
    {
      std::unique_lock lock(c.mutex);
      c.wake.wait(lock, [&] { return c.closing || !c.queue.empty(); });
      if (c.closing) return;
      m = std::move(c.queue.front());
      c.queue.pop_front();
      c.queued_bytes -= m->size();
    }
    std::size_t done = 0;
    while (done < m->size()) {
      const ssize_t n = send(c.fd, m->data() + done, m->size() - done, MSG_NOSIGNAL);
      if (n > 0) {
        done += static_cast<std::size_t>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      const bool stalled = n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK);
      if (stalled) {
        spdlog::warn("OpenIGTLink: {} took nothing for {} s: disconnected", c.peer,
                     static_cast<double>(config.stall_timeout_ns) / 1e9);
        count(&ServerCounters::stalled);
      }
      c.gone = true;
      tick();
      return;
    }
    count(&ServerCounters::sent);
  }
}

void Server::State::to(Client& c, SharedPacked message, bool image) {
  std::uint64_t lost = 0;
  {
    std::lock_guard lock(c.mutex);
    if (c.closing) return;
    if (image) {  // a newer frame replaces one still waiting: video to a slow client stays current
      const auto old = std::find(c.queue.begin(), c.queue.end(), c.queued_image);
      if (c.queued_image && old != c.queue.end()) {
        c.queued_bytes -= (*old)->size();
        c.queue.erase(old);
        ++lost;
      }
      c.queued_image = message;
    }
    while (!c.queue.empty() &&
           (c.queue.size() >= config.queue_messages || c.queued_bytes + message->size() > config.queue_bytes)) {
      c.queued_bytes -= c.queue.front()->size();
      c.queue.pop_front();
      ++lost;
    }
    c.queued_bytes += message->size();
    c.queue.push_back(std::move(message));
  }
  c.wake.notify_one();
  if (lost) count(&ServerCounters::lost, lost);
}

void Server::State::to_all(Packed message) {
  if (clients.empty()) return;
  auto shared = std::make_shared<const Packed>(std::move(message));
  for (auto& c : clients) to(*c, shared);
}

void Server::State::drop(Client& c, const std::string& why) {
  if (!why.empty()) {
    spdlog::warn("OpenIGTLink: {} sent {}: disconnected", c.peer, why);
    count(&ServerCounters::dropped);
  }
  {
    std::lock_guard lock(c.mutex);
    c.closing = true;
  }
  c.wake.notify_one();
  shutdown(c.fd, SHUT_RDWR);  // a send blocked on this client returns
  c.gone = true;
}

void Server::State::reap() {
  for (auto it = clients.begin(); it != clients.end();) {
    Client& c = **it;
    if (!c.gone) {
      ++it;
      continue;
    }
    {
      std::lock_guard lock(c.mutex);
      c.closing = true;
    }
    c.wake.notify_one();
    shutdown(c.fd, SHUT_RDWR);
    if (c.sender.joinable()) c.sender.join();
    close(c.fd);
    it = clients.erase(it);
  }
  client_count = static_cast<int>(clients.size());
}

void Server::State::read_client(Client& c, std::int64_t now) {
  if (c.gone) return;
  std::array<std::uint8_t, 16384> buf;
  const ssize_t n = recv(c.fd, buf.data(), buf.size(), MSG_DONTWAIT);
  if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
    spdlog::info("OpenIGTLink: {} disconnected", c.peer);
    c.gone = true;
    return;
  }
  if (n < 0) return;
  const core::Status read =
      c.requests.take(std::span(buf.data(), static_cast<std::size_t>(n)), now, [&](const Request& r) { answer(c, r); });
  if (auto type = c.requests.take_skipped_type())
    spdlog::info("OpenIGTLink: {} sent {}, which the unit does not take: skipped", c.peer, *type);
  if (!read) drop(c, read.error().message);
}

void Server::State::answer(Client& c, const Request& r) {
  const std::int64_t wall_now = wall.wall_ns(clock.now_ns());
  switch (r.kind) {
    case Request::Kind::get_transform:
      for (const auto& [name, e] : tools) {
        if (!r.device_name.empty() && r.device_name != name) continue;
        to(c, e.valid ? std::make_shared<const Packed>(pack_transform(name, e.pose, wall.wall_ns(e.t_ns)))
                      : status_of(name, e));
      }
      if (!r.device_name.empty() && !tools.contains(r.device_name))
        to(c, std::make_shared<const Packed>(
                  pack_status(r.device_name, StatusCode::not_found, "no such transform", "", wall_now)));
      break;
    case Request::Kind::get_status:
      for (const auto& [name, e] : tools)
        if (r.device_name.empty() || r.device_name == name) to(c, status_of(name, e));
      if (r.device_name.empty() || !tools.contains(r.device_name))
        to(c, std::make_shared<const Packed>(pack_status(r.device_name.empty() ? "Tracker" : r.device_name,
                                                         r.device_name.empty() ? StatusCode::ok : StatusCode::not_found,
                                                         "", r.device_name.empty() ? "serving" : "no such device",
                                                         wall_now)));
      break;
    case Request::Kind::get_polydata: {
      std::lock_guard lock(meshes_mutex);
      for (const auto& [name, mesh] : meshes)
        if (r.device_name.empty() || r.device_name == name) to(c, mesh);
      if (!r.device_name.empty() && !meshes.contains(r.device_name))
        to(c, std::make_shared<const Packed>(
                  pack_status(r.device_name, StatusCode::not_found, "no such mesh", "", wall_now)));
      break;
    }
    case Request::Kind::get_capability:
      to(c, std::make_shared<const Packed>(pack_capability(kSentTypes, wall_now)));
      break;
    case Request::Kind::start_tdata:
      c.tdata_interval_ns = static_cast<std::int64_t>(r.resolution_ms) * hal::kNsPerMs;
      c.next_tdata_ns = monotonic_ns();
      to(c, std::make_shared<const Packed>(pack_rts_tdata(true, wall_now)));
      break;
    case Request::Kind::stop_tdata:
      c.tdata_interval_ns.reset();
      to(c, std::make_shared<const Packed>(pack_rts_tdata(true, wall_now)));
      break;
    case Request::Kind::other: break;
  }
}

SharedPacked Server::State::status_of(const std::string& name, const ToolEntry& e) const {
  return std::make_shared<const Packed>(pack_status(name, e.valid ? StatusCode::ok : e.code, e.valid ? "" : e.why,
                                                    e.valid ? "tracking" : e.why, wall.wall_ns(e.t_ns)));
}

void Server::State::greet(Client& c) {
  for (const auto& [name, e] : tools) to(c, status_of(name, e));
  for (const auto& [name, text] : texts)
    to(c, std::make_shared<const Packed>(pack_string(name, text, wall.wall_ns(clock.now_ns()))));
}

void Server::State::drain(core::SpscQueue<Note>& queue) {
  Note n;
  while (queue.pop(n)) take(n);
}

void Server::State::take(const Note& n) {
  const std::string name(n.name.data());
  if (n.kind == Note::Kind::text) {
    const std::string text(n.text.data());
    auto [it, added] = texts.try_emplace(name, text);
    if (!added && it->second == text) return;
    it->second = text;
    to_all(pack_string(name, text, wall.wall_ns(n.t_ns)));
    return;
  }
  ToolEntry& e = tools[name];
  const bool valid = n.kind == Note::Kind::pose;
  const std::string why = valid ? std::string() : std::string(n.text.data());
  const bool changed = !e.sent_status || e.valid != valid || (!valid && (e.code != n.code || e.why != why));
  e.valid = valid;
  e.t_ns = n.t_ns;
  if (valid) {
    e.pose = n.pose;
    new_poses = true;
  } else {
    e.code = n.code;
    e.why = why;
  }
  if (changed) {
    e.sent_status = true;
    if (!clients.empty()) {
      const SharedPacked status = status_of(name, e);
      for (auto& c : clients) to(*c, status);
    }
  }
  if (valid) to_all(pack_transform(name, n.pose, wall.wall_ns(n.t_ns)));
}

void Server::State::send_tdata(std::int64_t now) {
  if (!new_poses) return;
  bool any_due = false;
  for (auto& c : clients) any_due |= c->tdata_interval_ns && now >= c->next_tdata_ns;
  if (!any_due) return;
  std::vector<NamedPose> poses;
  std::int64_t newest = 0;
  for (const auto& [name, e] : tools)
    if (e.valid) poses.push_back({name, e.pose}), newest = std::max(newest, e.t_ns);
  auto tdata = std::make_shared<const Packed>(pack_tdata(poses, wall.wall_ns(newest)));
  for (auto& c : clients)
    if (c->tdata_interval_ns && now >= c->next_tdata_ns) {
      to(*c, tdata);
      c->next_tdata_ns = now + *c->tdata_interval_ns;
    }
  new_poses = false;
}

void Server::State::pack_images() {
  while (true) {
    std::int64_t t_capture = 0;
    {
      std::unique_lock lock(image_mutex);
      image_wake.wait(lock, [&] { return frame_fresh || stopping; });
      if (stopping) return;
      camera::Frame f = frame;
      f.data = {frame_bytes.data(), f.data.size()};
      rgb.resize(static_cast<std::size_t>(video.width) * video.height * 3);
      const core::Status converted = camera::convert_to_rgb(f, rgb);
      frame_fresh = false;
      t_capture = f.t_capture_ns;
      if (!converted) {
        spdlog::warn("OpenIGTLink: no IMAGE of frame {}: {}", f.sequence, converted.error().message);
        continue;
      }
    }
    if (client_count.load() == 0) continue;
    std::span<const std::uint8_t> pixels = rgb;
    if (!map_x.empty()) {
      undistorted.resize(rgb.size());
      const int w = static_cast<int>(video.width), h = static_cast<int>(video.height);
      cv::Mat out(h, w, CV_8UC3, undistorted.data());
      cv::remap(cv::Mat(h, w, CV_8UC3, rgb.data()), out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
      pixels = undistorted;
    }
    if (config.image_channels == 1) {
      grey.resize(pixels.size() / 3);
      for (std::size_t k = 0; k < grey.size(); ++k)  // ITU-R BT.601 luma
        grey[k] = static_cast<std::uint8_t>(
            (299 * pixels[3 * k] + 587 * pixels[3 * k + 1] + 114 * pixels[3 * k + 2] + 500) / 1000);
      pixels = grey;
    }
    auto packed = std::make_shared<const Packed>(pack_image("Video", video.width, video.height, config.image_channels,
                                                            pixels, video.plane, wall.wall_ns(t_capture)));
    {
      std::lock_guard lock(packed_mutex);
      packed_image = std::move(packed);  // one the server thread has not sent yet is replaced
    }
    count(&ServerCounters::images);
    tick();
  }
}

void Server::State::send_image() {
  SharedPacked image;
  {
    std::lock_guard lock(packed_mutex);
    image = std::move(packed_image);
  }
  if (image)
    for (auto& c : clients) to(*c, image, true);
}

core::Result<std::unique_ptr<Server>> Server::start(const ServerConfig& config, const hal::Clock& clock) {
  if (auto s = check_config(config); !s) return s.error();
  auto state = std::make_unique<State>(config, clock);
  if (auto s = state->listen(); !s) return s.error();
  if (config.bind == "127.0.0.1")
    spdlog::info("OpenIGTLink: listening on 127.0.0.1:{}", state->bound_port);
  else
    spdlog::warn("OpenIGTLink: listening on {}:{}, open to other computers (openigtlink.allow_remote)", config.bind,
                 state->bound_port);
  if (config.image_hz > 0) state->image_period_ns = static_cast<std::int64_t>(1e9 / config.image_hz);
  State* s = state.get();
  state->thread = std::thread([s] { s->run(); });
  if (config.image_hz > 0) state->image_thread = std::thread([s] { s->pack_images(); });
  return std::unique_ptr<Server>(new Server(std::move(state)));
}

Server::Server(std::unique_ptr<State> state) : s_(std::move(state)) {}
Server::~Server() = default;

int Server::port() const { return s_->bound_port; }

namespace {

void post(core::SpscQueue<Note>& queue, const Note& n, std::atomic<std::uint64_t>& lost) {
  if (!queue.push(n)) lost.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace

void Server::publish_pose(std::string_view name, const core::Pose& pose, std::int64_t t_ns) {
  Note n;
  n.kind = Note::Kind::pose;
  copy_text(n.name, name);
  n.pose = pose;
  n.t_ns = t_ns;
  post(s_->tracker_notes, n, s_->notes_lost);
  s_->tick();
}

void Server::publish_invalid(std::string_view name, StatusCode code, std::string_view why, std::int64_t t_ns) {
  Note n;
  n.kind = Note::Kind::invalid;
  n.code = code;
  copy_text(n.name, name);
  copy_text(n.text, why);
  n.t_ns = t_ns;
  post(s_->tracker_notes, n, s_->notes_lost);
  s_->tick();
}

void Server::publish_text(std::string_view name, std::string_view text, std::int64_t t_ns) {
  Note n;
  n.kind = Note::Kind::text;
  copy_text(n.name, name);
  copy_text(n.text, text);
  n.t_ns = t_ns;
  post(s_->render_notes, n, s_->notes_lost);
  s_->tick();
}

void Server::offer_mesh(std::string_view name, std::span<const Eigen::Vector3f> points,
                        std::span<const std::uint32_t> triangles) {
  auto packed =
      std::make_shared<const Packed>(pack_polydata(name, points, triangles, s_->wall.wall_ns(s_->clock.now_ns())));
  std::lock_guard lock(s_->meshes_mutex);
  s_->meshes[std::string(name.substr(0, IGTL_HEADER_NAME_SIZE))] = std::move(packed);  // as the header names it
}

void Server::expect_video(const VideoForImages& video) {
  std::lock_guard lock(s_->image_mutex);
  s_->video = video;
  s_->frame_bytes.resize(video.max_bytes);
  s_->map_x.release(), s_->map_y.release();
  if (video.undistort) {
    core::UndistortionMap map = core::make_undistortion_map(*video.undistort, core::pinhole_of(*video.undistort));
    const int w = static_cast<int>(map.width), h = static_cast<int>(map.height);
    cv::Mat(h, w, CV_32F, map.source_x.data()).copyTo(s_->map_x);
    cv::Mat(h, w, CV_32F, map.source_y.data()).copyTo(s_->map_y);
  }
}

void Server::offer_frame(const camera::Frame& f) {
  State& s = *s_;
  if (s.image_period_ns == 0 || f.t_capture_ns - s.last_image_t_ns < s.image_period_ns * 9 / 10) return;
  std::unique_lock lock(s.image_mutex, std::try_to_lock);
  if (!lock || s.frame_fresh || f.data.size() > s.frame_bytes.size()) return;
  std::copy(f.data.begin(), f.data.end(), s.frame_bytes.begin());
  s.frame = f;
  s.frame.data = {s.frame_bytes.data(), f.data.size()};
  s.frame_fresh = true;
  s.last_image_t_ns = f.t_capture_ns;
  lock.unlock();
  s.image_wake.notify_one();
}

ServerCounters Server::counters() const {
  std::lock_guard lock(s_->counters_mutex);
  ServerCounters c = s_->counters;
  c.notes_lost = s_->notes_lost.load();
  return c;
}

int Server::clients() const { return s_->client_count.load(); }

}  // namespace lapnav::igtl
