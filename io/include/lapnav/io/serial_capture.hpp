#pragma once
// Reader for IGSTK's serial byte logs (docs/formats.md "IGSTK serial captures"): lines
//   "<time> : (INFO) <n>. command[<len>] <bytes>" and "... <n>. receive[<len>] <bytes>",
// bytes escaped as \xHH in .txt files and raw in .bin files. Request and reply share <n>;
// a reply may be logged in several receive chunks (a BX header, then its body).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "lapnav/core/result.hpp"

namespace lapnav::io {

struct CaptureExchange {
  int number = 0;
  std::vector<std::uint8_t> command;                // empty for a spontaneous reply
  std::vector<std::vector<std::uint8_t>> receives;  // chunks, in order
  std::vector<std::uint8_t> reply() const;          // chunks joined
};

struct SerialCapture {
  std::vector<CaptureExchange> exchanges;
  // Entries whose decoded length disagrees with the logged [len]: the log itself was damaged
  // (IGSTK's *Stress* files are, on purpose). Kept, since a driver must survive them.
  std::vector<std::string> length_mismatches;
};

enum class CaptureEncoding { escaped, raw };
core::Result<SerialCapture> read_serial_capture(const std::filesystem::path& path, CaptureEncoding encoding);

}  // namespace lapnav::io
