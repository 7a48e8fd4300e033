// libFuzzer: the MCAP reader (and the video messages' decoder) on any bytes, behind the MCAP
// magic and a header so that most inputs reach the records. Nothing may crash; every message
// handed over lies on a channel handed over before it; the damage reported lies inside the file
// and adds up to the damaged bytes; frames and samples decoded from any message stay inside it
// and finite.
#include <sys/mman.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "lapnav/io/mcap.hpp"
#include "lapnav/record/tracker_messages.hpp"
#include "lapnav/record/video_messages.hpp"

namespace {

struct Checking final : lapnav::io::McapVisitor {
  std::map<std::uint16_t, std::string> schemas;
  std::map<std::uint16_t, lapnav::io::McapChannel> channels;
  void schema(const lapnav::io::McapSchema& s) override { schemas[s.id] = s.name; }
  void channel(const lapnav::io::McapChannel& c) override {
    if (!channels.emplace(c.id, c).second) __builtin_trap();  // handed over twice
  }
  void message(const lapnav::io::McapChannel& c, const lapnav::io::McapMessage& m) override {
    if (!channels.count(m.channel_id) || c.id != m.channel_id) __builtin_trap();
    if (auto f = lapnav::record::decode_video_message(schemas[c.schema_id], c, m)) {
      if (f.value().data.size() > m.data.size()) __builtin_trap();
    }
    // A sample decoded from any message: its pose finite where it has one.
    if (auto s = lapnav::record::sample_from_message(c, m)) {
      const auto& x = s.value();
      if (!x.position_mm.allFinite() || (x.has_orientation && std::abs(x.orientation.norm() - 1) > 1e-5))
        __builtin_trap();
    }
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::uint8_t kPrefix[] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n', 0x01, 8, 0, 0, 0,
                                         0,    0,   0,   0,   0,   0,   0,    0,    0,    0, 0, 0};
  std::vector<std::uint8_t> file(kPrefix, kPrefix + sizeof kPrefix);
  file.insert(file.end(), data, data + size);
  const int fd = memfd_create("mcap", 0);
  if (fd < 0) return 0;
  if (write(fd, file.data(), file.size()) == static_cast<ssize_t>(file.size())) {
    Checking visitor;
    if (auto r = lapnav::io::read_mcap("/proc/self/fd/" + std::to_string(fd), visitor)) {
      std::uint64_t sum = 0;
      for (const auto& d : r.value().damage) {
        if (d.offset + d.length > file.size() || d.what.empty()) __builtin_trap();
        sum += d.length;
      }
      if (sum != r.value().damaged_bytes) __builtin_trap();
    }
  }
  close(fd);
  return 0;
}
