// libFuzzer: arbitrary bytes as one OpenIGTLink client's input, in pieces of the sizes the
// input's first byte picks, through the server's request reader. Nothing may crash; each request
// read is one the server can answer; an error ends the client, as the server ends it.
#include <cstdint>
#include <cstdlib>

#include "lapnav/igtl/request_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t piece = 1 + data[0] % 97;
  lapnav::igtl::RequestReader reader;
  std::int64_t now = 0;
  for (std::size_t at = 1; at < size; at += piece) {
    const std::span<const std::uint8_t> bytes(data + at, std::min(piece, size - at));
    const auto st = reader.take(bytes, now += 1'000'000, [](const lapnav::igtl::Request& r) {
      if (r.resolution_ms < 0 || r.device_name.size() > 20) std::abort();
    });
    if (!st) {
      if (st.error().message.empty()) std::abort();  // a refusal says what was wrong
      break;
    }
  }
  return 0;
}
