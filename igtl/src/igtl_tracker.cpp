#include "lapnav/igtl/igtl_tracker.hpp"

#include <igtlMessageHeader.h>
#include <igtlStatusMessage.h>
#include <igtlTrackingDataMessage.h>
#include <igtlTransformMessage.h>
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

#include "lapnav/igtl/messages.hpp"

namespace lapnav::igtl {
namespace {

constexpr std::uint64_t kMaxBody = 64u << 20;  // larger is not a tracker's message: passed over unread
constexpr std::string_view kSuffix = "ToTracker";
// The clock model's ticks: the message's wall-clock time in microseconds.
constexpr core::ClockAlignmentConfig kStampClock{.nominal_tick_hz = 1e6, .max_delay_ns = 100'000'000};

std::int64_t stamp_ns(std::uint64_t stamp) {  // 32 bits of seconds, 32 of a fraction
  return static_cast<std::int64_t>(stamp >> 32) * hal::kNsPerS +
         static_cast<std::int64_t>(((stamp & 0xffffffffULL) * 1'000'000'000ULL) >> 32);
}

template <class Message>
bool unpack(Message& m, std::span<const std::uint8_t> bytes) {
  auto header = ::igtl::MessageHeader::New();
  header->InitPack();
  std::memcpy(header->GetPackPointer(), bytes.data(), kHeaderSize);
  header->Unpack();
  m->SetMessageHeader(header);
  m->AllocatePack();
  std::memcpy(m->GetPackBodyPointer(), bytes.data() + kHeaderSize, bytes.size() - kHeaderSize);
  return (m->Unpack(1) & ::igtl::MessageHeader::UNPACK_BODY) != 0;
}

Eigen::Matrix4d to_eigen(const ::igtl::Matrix4x4& m) {
  Eigen::Matrix4d out;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out(r, c) = m[r][c];
  return out;
}

}  // namespace

std::string tool_name(std::string_view transform) {
  if (transform.size() > kSuffix.size() && transform.ends_with(kSuffix)) transform.remove_suffix(kSuffix.size());
  return std::string(transform);
}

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
      alignment_(kStampClock) {
  input_.reserve(1 << 16);
}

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
  input_.clear();
  skip_ = 0;
  alignment_.reset();  // a new connection may be a new server
  return {};
}

void IgtlTracker::stop() {
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
}

core::Result<std::size_t> IgtlTracker::read(std::span<core::ToolSample> out) {
  if (fd_ < 0) return core::Error{core::ErrorKind::port_io, where_ + ": not connected"};
  // Messages already here (a read that filled `out`) are taken without waiting for more bytes.
  const bool pending = input_.size() >= kHeaderSize;
  pollfd p{fd_, POLLIN, 0};
  if (poll(&p, 1, pending ? 0 : static_cast<int>(config_.read_wait_ns / hal::kNsPerMs)) > 0) {
    std::array<std::uint8_t, 16384> buf;
    const ssize_t got = recv(fd_, buf.data(), buf.size(), MSG_DONTWAIT);
    if (got == 0) return core::Error{core::ErrorKind::port_io, where_ + ": the server closed the connection"};
    if (got < 0 && errno != EAGAIN && errno != EINTR) {
      const std::string why = errno == ECONNRESET ? "the server closed the connection (reset)" : std::strerror(errno);
      return core::Error{core::ErrorKind::port_io, where_ + ": " + why};
    }
    std::span<const std::uint8_t> bytes(buf.data(), got > 0 ? static_cast<std::size_t>(got) : 0);
    const std::uint64_t passed = std::min<std::uint64_t>(skip_, bytes.size());
    skip_ -= passed;
    bytes = bytes.subspan(passed);
    input_.insert(input_.end(), bytes.begin(), bytes.end());
    received_ns_ = clock_.now_ns();
  }
  std::size_t n = 0, at = 0;
  while (input_.size() - at >= kHeaderSize && n < out.size()) {
    auto header = read_header(std::span<const std::uint8_t, kHeaderSize>(input_.data() + at, kHeaderSize));
    if (!header) {  // not OpenIGTLink: the stream cannot be followed
      input_.clear();
      counters_.malformed++;
      return core::Error{core::ErrorKind::port_io, where_ + ": the server sent " + header.error().message};
    }
    const std::uint64_t body = header.value().body_size;
    if (body > kMaxBody) {
      counters_.resyncs++;
      at += kHeaderSize;
      const std::uint64_t here = std::min<std::uint64_t>(body, input_.size() - at);
      at += here;
      skip_ = body - here;
      continue;
    }
    if (input_.size() - at < kHeaderSize + body) break;
    take(std::span(input_).subspan(at, kHeaderSize + body), received_ns_, out, n);
    at += kHeaderSize + body;
  }
  input_.erase(input_.begin(), input_.begin() + static_cast<std::ptrdiff_t>(at));
  counters_.samples += n;
  return n;
}

void IgtlTracker::take(std::span<const std::uint8_t> message, std::int64_t t_receive_ns,
                       std::span<core::ToolSample> out, std::size_t& n) {
  auto header = read_header(std::span<const std::uint8_t, kHeaderSize>(message.data(), kHeaderSize)).value();
  const auto wanted = [&](std::string_view name) {
    return std::find(config_.transforms.begin(), config_.transforms.end(), name) != config_.transforms.end();
  };
  if (header.type == "TRANSFORM" && wanted(header.device_name)) {
    auto m = ::igtl::TransformMessage::New();
    if (!unpack(m, message)) {
      counters_.crc_errors++;
      return;
    }
    counters_.replies++;
    ::igtl::Matrix4x4 matrix;
    m->GetMatrix(matrix);
    const Eigen::Matrix4d pose = to_eigen(matrix);
    emit(header.device_name, &pose, header.timestamp, t_receive_ns, out, n);
  } else if (header.type == "TDATA") {
    auto m = ::igtl::TrackingDataMessage::New();
    if (!unpack(m, message)) {
      counters_.crc_errors++;
      return;
    }
    counters_.replies++;
    for (int k = 0; k < m->GetNumberOfTrackingDataElements() && n < out.size(); ++k) {
      ::igtl::TrackingDataElement::Pointer e;
      m->GetTrackingDataElement(k, e);
      if (!wanted(e->GetName())) continue;
      ::igtl::Matrix4x4 matrix;
      e->GetMatrix(matrix);
      const Eigen::Matrix4d pose = to_eigen(matrix);
      emit(e->GetName(), &pose, header.timestamp, t_receive_ns, out, n);
    }
  } else if (header.type == "STATUS" && wanted(header.device_name)) {
    auto m = ::igtl::StatusMessage::New();
    if (!unpack(m, message)) {
      counters_.crc_errors++;
      return;
    }
    if (m->GetCode() != ::igtl::StatusMessage::STATUS_OK)
      emit(header.device_name, nullptr, header.timestamp, t_receive_ns, out, n);
  }
}

void IgtlTracker::emit(std::string_view transform, const Eigen::Matrix4d* matrix, std::uint64_t stamp,
                       std::int64_t t_receive_ns, std::span<core::ToolSample> out, std::size_t& n) {
  if (n >= out.size()) return;
  core::ToolSample& s = out[n++];
  s = core::ToolSample{};
  s.set_tool_name(tool_name(transform));
  s.t_receive_ns = t_receive_ns;
  s.device_frame = frame_++;
  // A server that does not stamp its messages (time 0): the sample is dated by its arrival.
  s.t_sample_ns = t_receive_ns;
  if (stamp != 0) {
    const core::ClockMapping mapped = alignment_.add(stamp_ns(stamp) / 1000, t_receive_ns);
    s.t_sample_ns = mapped.t_sample_ns;
    s.clock_suspect = mapped.suspect;
    counters_.clock_suspect += mapped.suspect;
  }
  if (!matrix) {
    s.status = core::ToolStatus::missing;
    return;
  }
  auto pose = core::pose_from_matrix(*matrix);
  if (!pose) {  // a matrix that is not a rigid motion: no pose, counted
    counters_.malformed++;
    s.status = core::ToolStatus::missing;
    return;
  }
  s.status = core::ToolStatus::ok;
  s.has_position = s.has_orientation = true;
  s.position_mm = pose.value().translation_mm;
  s.orientation = pose.value().rotation;
}

}  // namespace lapnav::igtl
