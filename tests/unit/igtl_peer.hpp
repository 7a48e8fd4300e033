#pragma once
// A client of the unit's OpenIGTLink server built on the protocol's reference implementation
// (libopenigtlink's message classes over a plain socket), for the tests: what it reads is what
// any peer would read. And raw messages, for the peers that lie.
#include <arpa/inet.h>
#include <igtlMessageHeader.h>
#include <igtl_header.h>
#include <igtl_util.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

namespace lapnav::test {

struct Received {
  igtl::MessageHeader::Pointer header;
  std::vector<std::uint8_t> body;
  std::string type() const { return header->GetDeviceType(); }
  std::string name() const { return header->GetDeviceName(); }
  std::int64_t wall_ns() const {
    unsigned sec = 0, nsec = 0;
    igtl::TimeStamp::Pointer ts = igtl::TimeStamp::New();
    header->GetTimeStamp(ts);
    ts->GetTimeStamp(&sec, &nsec);
    return static_cast<std::int64_t>(sec) * 1'000'000'000 + nsec;
  }
  // The body unpacked into `message` (a fresh New() of its type), its CRC checked.
  template <class Pointer>
  bool unpack(Pointer& message) const {
    message->SetMessageHeader(header);
    message->AllocatePack();
    std::copy(body.begin(), body.end(), static_cast<std::uint8_t*>(message->GetPackBodyPointer()));
    return (message->Unpack(1) & igtl::MessageHeader::UNPACK_BODY) != 0;
  }
};

class Peer {
 public:
  ~Peer() { close(); }
  bool connect(int port) {
    fd_ = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    return ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  // The next message, or nothing within `timeout_ms` or when the server closed.
  std::optional<Received> next(int timeout_ms = 3000) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    Received r;
    r.header = igtl::MessageHeader::New();
    r.header->InitPack();
    if (!read_exactly(static_cast<std::uint8_t*>(r.header->GetPackPointer()),
                      static_cast<std::size_t>(r.header->GetPackSize()), deadline))
      return std::nullopt;
    r.header->Unpack();
    r.body.resize(static_cast<std::size_t>(r.header->GetBodySizeToRead()));
    if (!read_exactly(r.body.data(), r.body.size(), deadline + std::chrono::seconds(5))) return std::nullopt;
    return r;
  }
  // The next message of `type` (others read and passed over).
  std::optional<Received> next_of(const std::string& type, int timeout_ms = 3000) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::chrono::steady_clock::now() < deadline) {
      auto r = next(timeout_ms);
      if (!r) return std::nullopt;
      if (r->type() == type) return r;
    }
    return std::nullopt;
  }
  template <class Pointer>
  bool send(Pointer& message) {
    message->Pack();
    const auto* p = static_cast<const std::uint8_t*>(message->GetPackPointer());
    return send_bytes(std::vector<std::uint8_t>(p, p + message->GetPackSize()));
  }
  bool send_bytes(const std::vector<std::uint8_t>& bytes) {
    return ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(bytes.size());
  }
  // Whether the server closed the connection within `timeout_ms`, passing over what it sent.
  bool closed_by_server(int timeout_ms) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    std::vector<std::uint8_t> sink(65536);
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 50) <= 0) continue;
      const ssize_t n = recv(fd_, sink.data(), sink.size(), 0);
      if (n <= 0) return true;
    }
    return false;
  }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  int fd() const { return fd_; }

 private:
  bool read_exactly(std::uint8_t* out, std::size_t size, std::chrono::steady_clock::time_point deadline) {
    std::size_t done = 0;
    while (done < size) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return false;
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
      const ssize_t n = recv(fd_, out + done, size - done, 0);
      if (n <= 0) return false;
      done += static_cast<std::size_t>(n);
    }
    return true;
  }
  int fd_ = -1;
};

// A message as raw bytes: a header for `body` with the CRC-64 the library computes, then
// `mangle` applied to the header (a wrong CRC, a version): what a peer that lies would send.
inline std::vector<std::uint8_t> raw_message(const char* type, const char* name, const std::vector<std::uint8_t>& body,
                                             void (*mangle)(igtl_header&) = nullptr) {
  igtl_header h{};
  h.version = 1;
  std::memcpy(h.name, type, std::min(std::strlen(type), sizeof h.name));
  std::memcpy(h.device_name, name, std::min(std::strlen(name), sizeof h.device_name));
  h.body_size = body.size();
  h.crc = crc64(const_cast<std::uint8_t*>(body.data()), body.size(), 0ULL);
  if (mangle) mangle(h);
  igtl_header_convert_byte_order(&h);
  std::vector<std::uint8_t> out(sizeof h + body.size());
  std::memcpy(out.data(), &h, sizeof h);
  std::copy(body.begin(), body.end(), out.begin() + sizeof h);
  return out;
}

}  // namespace lapnav::test
