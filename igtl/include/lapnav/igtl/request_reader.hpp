#pragma once
// What one client sends, read as it arrives (docs/openigtlink.md): whole requests
// out, each checked (its header, its body's size for its type, its CRC-64); a message of a type
// the unit does not take skipped unread; anything else an error that names what was wrong, after
// which the server drops the client.
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "lapnav/igtl/messages.hpp"

namespace lapnav::igtl {

class RequestReader {
 public:
  static constexpr int kMaxRequestsPerSecond = 500;             // more from one client is a flood
  static constexpr std::uint64_t kMaxSkippedBody = 256u << 20;  // the largest message skipped

  // The bytes a client sent at now_ns; `on_request` for each whole request, in order.
  core::Status take(std::span<const std::uint8_t> bytes, std::int64_t now_ns,
                    const std::function<void(const Request&)>& on_request);
  // Part of a message held since this time, or nothing held.
  std::optional<std::int64_t> partial_since_ns() const;
  std::size_t held() const { return input_.size(); }
  // The first type skipped, once, for the server to log.
  std::optional<std::string> take_skipped_type();

 private:
  std::vector<std::uint8_t> input_;
  std::uint64_t skip_ = 0;  // bytes of a skipped message still to come
  std::int64_t partial_since_ns_ = 0;
  std::optional<std::string> skipped_type_;
  bool told_skipped_ = false;
  std::int64_t window_start_ns_ = INT64_MIN / 2;
  int window_requests_ = 0;
};

}  // namespace lapnav::igtl
