#include "lapnav/igtl/request_reader.hpp"

#include <algorithm>

#include "lapnav/hal/clock.hpp"

namespace lapnav::igtl {

core::Status RequestReader::take(std::span<const std::uint8_t> bytes, std::int64_t now_ns,
                                 const std::function<void(const Request&)>& on_request) {
  const std::uint64_t skipped = std::min<std::uint64_t>(skip_, bytes.size());
  skip_ -= skipped;
  bytes = bytes.subspan(skipped);
  if (input_.empty() && !bytes.empty()) partial_since_ns_ = now_ns;
  input_.insert(input_.end(), bytes.begin(), bytes.end());
  std::size_t at = 0;
  core::Status status;
  while (input_.size() - at >= kHeaderSize) {
    auto header = read_header(std::span<const std::uint8_t, kHeaderSize>(input_.data() + at, kHeaderSize));
    if (!header) {
      status = header.error();
      break;
    }
    const Header& h = header.value();
    if (!is_known_type(h.type)) {
      status = core::invalid("the unknown message type '" + h.type + "'");
      break;
    }
    const std::uint64_t limit = max_request_body(h.type);
    if (limit == UINT64_MAX) {  // a type the unit does not take
      if (h.body_size > kMaxSkippedBody) {
        status = core::invalid("a " + h.type + " of " + std::to_string(h.body_size) + " bytes, more than the " +
                               std::to_string(kMaxSkippedBody >> 20) + " MiB the unit skips");
        break;
      }
      if (!told_skipped_) skipped_type_ = h.type, told_skipped_ = true;
      at += kHeaderSize;
      const std::uint64_t here = std::min<std::uint64_t>(h.body_size, input_.size() - at);
      at += here;
      skip_ = h.body_size - here;
      continue;
    }
    if (h.body_size > limit) {
      status = core::invalid("a " + h.type + " with a body of " + std::to_string(h.body_size) +
                             " bytes, where it has at most " + std::to_string(limit));
      break;
    }
    if (input_.size() - at < kHeaderSize + h.body_size) break;
    if (now_ns - window_start_ns_ > hal::kNsPerS) window_start_ns_ = now_ns, window_requests_ = 0;
    if (++window_requests_ > kMaxRequestsPerSecond) {
      status = core::invalid("more than " + std::to_string(kMaxRequestsPerSecond) + " messages in a second (a flood)");
      break;
    }
    auto request = read_request(h, std::span(input_).subspan(at + kHeaderSize, h.body_size));
    if (!request) {
      status = request.error();
      break;
    }
    at += kHeaderSize + h.body_size;
    on_request(request.value());
  }
  input_.erase(input_.begin(), input_.begin() + static_cast<std::ptrdiff_t>(at));
  if (at > 0 && !input_.empty()) partial_since_ns_ = now_ns;
  return status;
}

std::optional<std::int64_t> RequestReader::partial_since_ns() const {
  if (input_.empty()) return std::nullopt;
  return partial_since_ns_;
}

std::optional<std::string> RequestReader::take_skipped_type() {
  auto t = std::move(skipped_type_);
  skipped_type_.reset();
  return t;
}

}  // namespace lapnav::igtl
