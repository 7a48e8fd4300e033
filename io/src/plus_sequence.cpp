#include "lapnav/io/plus_sequence.hpp"

#include <charconv>
#include <fstream>
#include <sstream>

namespace lapnav::io {
namespace {

constexpr std::size_t kMaxFrames = 1'000'000;  // 7 hours at 40 Hz; a larger index is a damaged file

core::Error bad(const std::filesystem::path& path, int line, const std::string& what) {
  return core::invalid(path.string() + ":" + std::to_string(line), what);
}

std::string trim(std::string s) {
  const auto a = s.find_first_not_of(" \t\r");
  const auto b = s.find_last_not_of(" \t\r");
  return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

core::Result<PlusSequence> read_plus_sequence(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return core::invalid("cannot open " + path.string());
  PlusSequence seq;
  std::string line;
  int n = 0;
  bool saw_header = false;
  while (std::getline(in, line)) {
    ++n;
    const auto eq = line.find(" = ");
    if (eq == std::string::npos) {
      if (trim(line).empty()) continue;
      return bad(path, n, "expected 'key = value'");
    }
    const std::string key = trim(line.substr(0, eq)), value = trim(line.substr(eq + 3));
    if (key == "ObjectType") saw_header = true;
    if (key == "ElementDataFile") break;  // pixel data follows
    if (key.rfind("Seq_Frame", 0) != 0) continue;
    const auto us = key.find('_', 9);
    if (us == std::string::npos) return bad(path, n, "frame field '" + key + "' has no frame number");
    std::size_t index = 0;
    const auto [p, ec] = std::from_chars(key.data() + 9, key.data() + us, index);
    if (ec != std::errc() || p != key.data() + us) return bad(path, n, "frame field '" + key + "' has no frame number");
    if (index >= kMaxFrames) return bad(path, n, "frame number " + std::to_string(index) + " is beyond 10^6 frames");
    if (index >= seq.frames.size()) seq.frames.resize(index + 1);
    PlusFrame& f = seq.frames[index];
    const std::string field = key.substr(us + 1);
    std::istringstream vs(value);
    if (field == "Timestamp" || field == "UnfilteredTimestamp") {
      double t = 0;
      if (!(vs >> t)) return bad(path, n, field + ": expected seconds, got '" + value + "'");
      (field == "Timestamp" ? f.timestamp_s : f.unfiltered_timestamp_s) = t;
    } else if (field == "FrameNumber") {
      std::int64_t k = 0;
      if (!(vs >> k)) return bad(path, n, "FrameNumber: expected an integer, got '" + value + "'");
      f.frame_number = k;
    } else if (ends_with(field, "TransformStatus")) {
      const std::string name = field.substr(0, field.size() - 15);
      if (value != "OK" && value != "INVALID") return bad(path, n, field + ": expected OK or INVALID");
      f.transforms[name].valid = value == "OK";
    } else if (ends_with(field, "Transform")) {
      Eigen::Matrix4d m;
      for (int i = 0; i < 16; ++i)
        if (!(vs >> m(i / 4, i % 4))) return bad(path, n, field + ": expected 16 numbers");
      const std::string name = field.substr(0, field.size() - 9);
      auto pose = core::pose_from_matrix(m);
      if (!pose) return bad(path, n, field + ": " + pose.error().message);
      f.transforms[name].pose = pose.value();
    }
  }
  if (!saw_header) return core::invalid(path.string() + ": not a MetaImage header");
  return seq;
}

}  // namespace lapnav::io
