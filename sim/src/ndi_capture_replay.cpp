#include "lapnav/sim/ndi_capture_replay.hpp"

#include "lapnav/emtracker/ndi_codec.hpp"

namespace lapnav::sim {
namespace {
std::string command_name(const std::string& c) { return c.substr(0, c.find_first_of(": \r")); }
std::string as_text(const std::vector<std::uint8_t>& b) {
  std::string s(b.begin(), b.end());
  if (!s.empty() && s.back() == '\r') s.pop_back();
  return s;
}
}  // namespace

NdiCaptureReplay::NdiCaptureReplay(const hal::Clock& clock, io::SerialCapture capture, std::optional<std::string> link)
    : SerialDeviceEmulator(clock, FaultSpec{}, 1, std::move(link)), capture_(std::move(capture)) {}

void NdiCaptureReplay::on_bytes(std::span<const std::uint8_t> bytes) {
  for (std::uint8_t b : bytes) {
    if (b == '\r') {
      answer(line_);
      line_.clear();
    } else {
      line_ += static_cast<char>(b);
    }
  }
}

void NdiCaptureReplay::answer(const std::string& command) {
  const auto& ex = capture_.exchanges;
  const std::string name = command_name(command);
  // Search only the current recorded session: up to the next INIT (past it for an INIT).
  std::size_t end = cursor_;
  for (bool passed_init = false; end < ex.size(); ++end) {
    if (command_name(as_text(ex[end].command)) != "INIT") continue;
    if (name == "INIT" && !passed_init) {
      passed_init = true;
      continue;
    }
    break;
  }
  std::size_t found = end;
  for (std::size_t i = cursor_; i < end && found == end; ++i)
    if (as_text(ex[i].command) == command) found = i;
  if (found == end) {
    for (std::size_t i = cursor_; i < end && found == end; ++i)
      if (command_name(as_text(ex[i].command)) == name) found = i;
    if (found == end) {
      if (cursor_ < ex.size()) send(emtracker::ndi::make_reply("ERROR01"));
      return;
    }
    ++substitutions_;
  }
  cursor_ = found + 1;
  const auto reply = ex[found].reply();
  send(reply);
  // A recorded COMM that was accepted changes the rate from the next byte on (docs/protocols.md §1.6).
  if (command_name(command) == "COMM" && as_text(reply).rfind("OKAY", 0) == 0 && command.size() >= 6) {
    static constexpr int kRates[] = {9600, 14400, 19200, 38400, 57600, 115200, 921600, 1228739};
    const char b = command[5];
    baud_ = b >= '0' && b <= '7' ? kRates[b - '0'] : b == 'A' ? 230400 : baud_;
  }
}

}  // namespace lapnav::sim
