#include "lapnav/emtracker/bird_tracker.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <vector>

namespace lapnav::emtracker {
namespace {
using core::Error;
using core::ErrorKind;

constexpr std::uint8_t kPoint = 'B', kStream = '@', kExamine = 'O', kChange = 'P';
constexpr std::uint8_t kParamRevision = 1, kParamScaling = 3, kParamGroupMode = 35, kParamAutoConfig = 50;
}  // namespace

BirdTracker::BirdTracker(hal::SerialPort& port, const hal::Clock& clock, BirdConfig config)
    : port_(port), clock_(clock), cfg_(config) {
  cfg_.birds = std::clamp(cfg_.birds, 1, 14);
  full_scale_mm_.fill(bird::full_scale_mm(false));
}

void BirdTracker::prefix(int address, std::vector<std::uint8_t>& out) const {
  if (cfg_.birds > 1) out.push_back(static_cast<std::uint8_t>(0xF0 + address));  // RS232 TO FBB
}

core::Status BirdTracker::write(std::initializer_list<std::uint8_t> bytes) {
  const auto r = port_.write({bytes.begin(), bytes.size()});  // no copy: POINT is on the sample path
  if (r.error) return port_io_error(port_, r.error);
  return {};
}

core::Status BirdTracker::examine(int address, std::uint8_t parameter, std::span<std::uint8_t> reply) {
  port_.flush_input();
  std::vector<std::uint8_t> cmd;
  prefix(address, cmd);
  cmd.push_back(kExamine);
  cmd.push_back(parameter);
  if (auto w = port_.write(cmd); w.error) return port_io_error(port_, w.error);
  std::size_t got = 0;
  const std::int64_t deadline = clock_.now_ns() + std::int64_t{cfg_.command_timeout_ms} * hal::kNsPerMs;
  while (got < reply.size()) {
    const std::int64_t left = deadline - clock_.now_ns();
    if (left <= 0) {
      ++counters_.timeouts;
      return Error{ErrorKind::timeout, "EXAMINE VALUE " + std::to_string(parameter) + " of bird " +
                                           std::to_string(address) + ": " + std::to_string(got) + " of " +
                                           std::to_string(reply.size()) + " bytes in " +
                                           std::to_string(cfg_.command_timeout_ms) + " ms"};
    }
    const auto r =
        port_.read(reply.subspan(got), std::chrono::milliseconds(std::max<std::int64_t>(1, left / hal::kNsPerMs)));
    if (r.error) return port_io_error(port_, r.error);
    got += r.bytes;
  }
  ++counters_.replies;
  return {};
}

core::Status BirdTracker::open() {
  tracking_ = false;
  if (auto s = open_serial_port(port_, {cfg_.baud, false}); !s) return s;
  // RTS high holds the bird in reset (docs/protocols.md §2.1). A pty or a 3-wire cable has no RTS: skip.
  if (!port_.set_rts(true)) {
    clock_.sleep_for_ns(std::int64_t{cfg_.rts_reset_ms} * hal::kNsPerMs);
    port_.set_rts(false);
    clock_.sleep_for_ns(std::int64_t{cfg_.wake_ms} * hal::kNsPerMs);
  } else {
    spdlog::debug("minibird: {} has no RTS line; no hardware reset", port_.path());
  }
  if (auto s = write({kPoint}); !s)
    return s;  // leave stream mode before anything else (docs/protocols.md §4.3 item 20)
  clock_.sleep_for_ns(20 * hal::kNsPerMs);
  std::array<std::uint8_t, 2> rev{};
  if (auto s = examine(1, kParamRevision, rev); !s) {
    if (s.error().kind == ErrorKind::port_io) return s;
    return Error{ErrorKind::no_answer, "no bird answers on " + port_.path() + " at " + std::to_string(cfg_.baud) +
                                           " baud: check the port and that the DIP-switch baud rate matches --baud"};
  }
  revision_ = rev;
  spdlog::info("minibird: firmware {}.{}", rev[0], rev[1]);
  if (cfg_.birds > 1) {
    if (auto s = write({kChange, kParamAutoConfig, static_cast<std::uint8_t>(cfg_.birds)}); !s) return s;
    clock_.sleep_for_ns(std::int64_t{cfg_.autoconfig_ms} * hal::kNsPerMs);
    if (auto s = write({kChange, kParamGroupMode, 1}); !s) return s;
  }
  for (int a = 1; a <= cfg_.birds; ++a) {
    std::array<std::uint8_t, 2> scaling{};
    if (auto s = examine(a, kParamScaling, scaling); !s) return s;
    full_scale_mm_[static_cast<std::size_t>(a)] = bird::full_scale_mm(scaling[0] == 1);
    std::vector<std::uint8_t> cmd;
    prefix(a, cmd);
    cmd.push_back(static_cast<std::uint8_t>(cfg_.format));
    if (auto w = port_.write(cmd); w.error) return port_io_error(port_, w.error);
  }
  framer_.set_layout({cfg_.format, false, cfg_.birds > 1}, static_cast<std::uint8_t>(cfg_.birds));
  return {};
}

core::Status BirdTracker::start() {
  port_.flush_input();
  framer_.reset();
  records_.fill(0);
  if (cfg_.stream) {
    if (auto s = write({kStream}); !s) return s;
  }
  tracking_ = true;
  return {};
}

core::Result<std::size_t> BirdTracker::read(std::span<core::ToolSample> out) {
  if (!tracking_) return core::invalid("minibird: read before start");
  if (!cfg_.stream) {
    if (auto s = write({kPoint}); !s) return s.error();
  }
  const std::uint64_t resyncs = framer_.resyncs(), addresses = framer_.bad_addresses();
  std::size_t n = 0;
  const std::size_t want = cfg_.stream ? 1 : static_cast<std::size_t>(cfg_.birds);
  const bird::RecordLayout layout{cfg_.format, false, cfg_.birds > 1};
  const std::int64_t deadline = clock_.now_ns() + std::int64_t{cfg_.record_timeout_ms} * hal::kNsPerMs;
  bool timed_out = false;
  while (n < want) {
    const std::int64_t left = deadline - clock_.now_ns();
    if (left <= 0) {
      timed_out = true;
      break;
    }
    // Never read more than `out` can hold: a partial record carries over, nothing is dropped.
    const std::size_t room = std::min(rx_.size(), (out.size() - n) * layout.bytes());
    if (room == 0) break;
    const auto r =
        port_.read({rx_.data(), room}, std::chrono::milliseconds(std::max<std::int64_t>(1, left / hal::kNsPerMs)));
    if (r.error) return port_io_error(port_, r.error);
    const std::int64_t t_ns = clock_.now_ns();
    framer_.push({rx_.data(), r.bytes}, [&](std::span<const std::uint8_t> rec) {
      bird::BirdRecord br;
      const int address = layout.group ? rec.back() : 1;
      if (bird::decode_record(rec, layout, full_scale_mm_[static_cast<std::size_t>(address)], br) !=
          bird::RecordError::ok) {
        ++counters_.malformed;
        return;
      }
      ++counters_.replies;
      core::ToolSample& s = out[n++];
      s = core::ToolSample{};
      s.t_receive_ns = t_ns;
      // Birds keep no clock: the record was measured before its bytes crossed the wire.
      s.t_sample_ns = t_ns - static_cast<std::int64_t>(rec.size()) * 10 * hal::kNsPerS / port_.settings().baud;
      s.device_frame = records_[static_cast<std::size_t>(address)]++;
      s.set_tool_name("bird" + std::to_string(address));
      s.status = core::ToolStatus::ok;
      s.device_flags = br.button;
      s.has_position = br.has_position;
      s.has_orientation = br.has_orientation;
      s.position_mm = br.position_mm;
      s.orientation = br.orientation;
    });
  }
  counters_.resyncs += framer_.resyncs() - resyncs;
  counters_.malformed += framer_.bad_addresses() - addresses;
  counters_.samples += n;
  if (timed_out) {
    ++counters_.timeouts;
    // A flock in point mode may answer for some birds only: what did arrive is kept.
    if (n == 0)
      return Error{ErrorKind::timeout, "no complete record within " + std::to_string(cfg_.record_timeout_ms) + " ms"};
  }
  return n;
}

void BirdTracker::stop() {
  if (!port_.is_open()) return;
  (void)write({kPoint});  // ends a stream
  tracking_ = false;
  port_.flush_input();
  port_.close();
}

}  // namespace lapnav::emtracker
