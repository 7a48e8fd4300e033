#include "lapnav/io/serial_capture.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <iterator>
#include <sstream>

namespace lapnav::io {
namespace {

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

// Finds the next "<n>. command[<len>] " or "<n>. receive[<len>] " at or after pos.
struct Marker {
  std::size_t begin = 0;  // first payload byte
  int number = 0;
  bool is_command = false;
  std::size_t length = 0;
};

bool next_marker(const std::string& s, std::size_t& pos, Marker& m) {
  for (;;) {
    const std::size_t c = s.find(". command[", pos);
    const std::size_t r = s.find(". receive[", pos);
    const std::size_t at = std::min(c, r);
    if (at == std::string::npos) return false;
    pos = at + 1;
    std::size_t d = at;
    while (d > 0 && std::isdigit(static_cast<unsigned char>(s[d - 1]))) --d;
    const std::size_t open = at + 9;  // index of '['
    const std::size_t close = s.find(']', open);
    if (d == at || close == std::string::npos || close + 1 >= s.size() || s[close + 1] != ' ') continue;
    // Digits only (stoul would take "-8" and wrap), and few enough not to overflow.
    const std::string_view len = std::string_view(s).substr(open + 1, close - open - 1);
    if (len.empty() || len.size() > 9 || at - d > 9 ||
        !std::all_of(len.begin(), len.end(), [](char digit) { return digit >= '0' && digit <= '9'; }))
      continue;
    m.number = std::stoi(s.substr(d, at - d));
    m.length = std::stoul(std::string(len));
    m.is_command = at == c;
    m.begin = close + 2;
    return true;
  }
}

}  // namespace

std::vector<std::uint8_t> CaptureExchange::reply() const {
  std::vector<std::uint8_t> all;
  for (const auto& chunk : receives) all.insert(all.end(), chunk.begin(), chunk.end());
  return all;
}

core::Result<SerialCapture> read_serial_capture(const std::filesystem::path& path, CaptureEncoding enc) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return core::invalid(path.string() + ": cannot open the capture file");
  const std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  SerialCapture cap;
  std::size_t pos = 0;
  Marker m;
  while (next_marker(s, pos, m)) {
    std::vector<std::uint8_t> bytes;
    if (enc == CaptureEncoding::raw) {
      const std::size_t end = m.begin + std::min(m.length, s.size() - m.begin);
      bytes.assign(s.begin() + static_cast<std::ptrdiff_t>(m.begin), s.begin() + static_cast<std::ptrdiff_t>(end));
      pos = end;
    } else {
      std::size_t i = m.begin;
      while (i < s.size() && s[i] != '\n') {
        if (s[i] == '\\' && i + 1 < s.size() && s[i + 1] == '\\') {  // the logger doubles a backslash
          bytes.push_back('\\');
          i += 2;
        } else if (s[i] == '\\' && i + 3 < s.size() && s[i + 1] == 'x' && hex_digit(s[i + 2]) >= 0 &&
                   hex_digit(s[i + 3]) >= 0) {
          bytes.push_back(static_cast<std::uint8_t>(hex_digit(s[i + 2]) * 16 + hex_digit(s[i + 3])));
          i += 4;
        } else {
          bytes.push_back(static_cast<std::uint8_t>(s[i++]));
        }
      }
      if (!bytes.empty() && bytes.back() == '\r' && m.length == bytes.size() - 1) bytes.pop_back();  // CRLF log
      pos = i;
    }
    if (bytes.size() != m.length) {
      std::ostringstream os;
      os << path.filename().string() << ": entry " << m.number << (m.is_command ? " command" : " receive") << " logs "
         << m.length << " bytes but holds " << bytes.size();
      cap.length_mismatches.push_back(os.str());
    }
    if (m.is_command || cap.exchanges.empty() || cap.exchanges.back().number != m.number)
      cap.exchanges.push_back(CaptureExchange{m.number, {}, {}});
    auto& ex = cap.exchanges.back();
    if (m.is_command) {
      ex.command = std::move(bytes);
    } else {
      ex.receives.push_back(std::move(bytes));
    }
  }
  if (cap.exchanges.empty())
    return core::invalid(path.string() + ": no 'N. command[len]' or 'N. receive[len]' entries found");
  return cap;
}

}  // namespace lapnav::io
