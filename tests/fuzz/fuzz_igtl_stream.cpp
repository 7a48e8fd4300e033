// libFuzzer: arbitrary bytes as what an OpenIGTLink server sends the unit's igtl:// tracker, in
// pieces of the sizes the input's first byte picks, through its transform stream. Nothing may
// crash, and every sample it gives with a pose holds finite numbers and a unit quaternion.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>

#include "lapnav/igtl/transform_stream.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t piece = 1 + data[0] % 97;
  lapnav::igtl::TransformStream stream({"StylusToTracker", "Tracker"});
  lapnav::emtracker::LinkCounters counters;
  std::array<lapnav::core::ToolSample, 4> out;
  std::int64_t now = 0;
  for (std::size_t at = 1; at < size; at += piece) {
    stream.add(std::span(data + at, std::min(piece, size - at)), now += 1'000'000);
    while (true) {
      auto n = stream.take(out, counters);
      if (!n) return 0;  // not OpenIGTLink: the link is dropped
      for (std::size_t k = 0; k < n.value(); ++k) {
        const lapnav::core::ToolSample& s = out[k];
        if (s.has_pose() && (!s.position_mm.allFinite() || std::abs(s.orientation.norm() - 1) > 1e-6)) std::abort();
      }
      if (n.value() < out.size()) break;
    }
  }
  return 0;
}
