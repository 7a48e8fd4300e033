// libFuzzer: arbitrary bytes through the bird record framer and decoder for every layout.
// Nothing may crash; every decoded rotation must be a unit quaternion and positions finite.
#include <cmath>
#include <cstdint>

#include "lapnav/emtracker/bird_codec.hpp"

namespace bird = lapnav::emtracker::bird;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const auto format = bird::format_from_byte(static_cast<std::uint8_t>("VWXYZ\\]"[data[0] % 7]));
  const bird::RecordLayout layout{*format, (data[0] & 0x10) != 0, (data[0] & 0x20) != 0};
  bird::RecordFramer framer(layout, 14);
  framer.push(std::span(data + 1, size - 1), [&](std::span<const std::uint8_t> rec) {
    bird::BirdRecord r;
    if (bird::decode_record(rec, layout, bird::full_scale_mm(data[0] & 0x40), r) != bird::RecordError::ok) return;
    if (!(std::abs(r.orientation.norm() - 1.0) < 1e-9) || !r.position_mm.allFinite()) __builtin_trap();
  });
  return 0;
}
