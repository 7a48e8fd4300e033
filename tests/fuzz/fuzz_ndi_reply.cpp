// libFuzzer: arbitrary bytes through the NDI reply framer and every parser. Nothing may
// crash, and whatever parses as a tracking reply must hold only unit quaternions and
// finite numbers.
#include <cmath>
#include <cstdint>
#include <cstring>

#include "lapnav/emtracker/ndi_codec.hpp"

namespace ndi = lapnav::emtracker::ndi;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  ndi::ReplyFramer framer;
  std::size_t fed = 0;
  while (fed < size) {
    auto space = framer.free_space();
    const std::size_t n = std::min(space.size(), size - fed);
    std::memcpy(space.data(), data + fed, n);
    framer.commit(n);
    fed += n;
    for (auto f = framer.next(); f.kind != ndi::ReplyFramer::Kind::none; f = framer.next()) {
      ndi::TrackingReply r;
      for (const std::uint16_t option :
           {std::uint16_t{0x0001}, std::uint16_t{0x0801}, std::uint16_t{0x1005}, std::uint16_t{0x0003}}) {
        ndi::ParseError e;
        if (f.kind == ndi::ReplyFramer::Kind::binary) {
          e = ndi::parse_bx(f.bytes, r, option);
        } else {
          const std::string_view line(reinterpret_cast<const char*>(f.bytes.data()), f.bytes.size());
          const auto checked = ndi::check_reply_line(line);
          ndi::classify(checked.payload);
          std::vector<ndi::PhsrEntry> list;
          ndi::parse_phsr(line, list);
          e = ndi::parse_tx(line, r, option);  // unchecked line: the parser must hold on its own
        }
        if (e != ndi::ParseError::ok) continue;
        for (std::size_t i = 0; i < r.count; ++i) {
          const auto& h = r.handles[i];
          if (!h.has_transform) continue;
          const double norm = std::sqrt(h.q[0] * h.q[0] + h.q[1] * h.q[1] + h.q[2] * h.q[2] + h.q[3] * h.q[3]);
          if (!(std::abs(norm - 1.0) < 1e-9) || !std::isfinite(h.t_mm[0] + h.t_mm[1] + h.t_mm[2])) __builtin_trap();
        }
      }
    }
  }
  return 0;
}
