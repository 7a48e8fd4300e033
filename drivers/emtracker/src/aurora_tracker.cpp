#include "lapnav/emtracker/aurora_tracker.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <set>

namespace lapnav::emtracker {
namespace {

using core::Error;
using core::ErrorKind;

std::string hex4(unsigned v) { return ndi::hex2((v >> 8) & 0xFF) + ndi::hex2(v & 0xFF); }

std::string device_error_message(std::string_view name, std::string_view params, int code) {
  std::string m = std::string(name) + ":" + std::string(params) + " answered ERROR" +
                  ndi::hex2(static_cast<unsigned>(code)) + " (" + std::string(ndi::error_meaning(code)) + ")";
  if (code == 0x0C) m += "; if the Aurora was just switched on, wait until its LED stops flashing";
  return m;
}

}  // namespace

int ndi_baud_code(int baud) {
  switch (baud) {
    case 9600: return 0;
    case 14400: return 1;
    case 19200: return 2;
    case 38400: return 3;
    case 57600: return 4;
    case 115200: return 5;
    case 921600: return 6;
    case 1228739: return 7;
    case 230400: return 0xA;
    default: return -1;
  }
}

AuroraTracker::AuroraTracker(hal::SerialPort& port, const hal::Clock& clock, AuroraConfig config)
    : port_(port), clock_(clock), cfg_(config), device_clock_({.nominal_tick_hz = config.frame_rate_hz}) {
  poll_command_ = ndi::make_command(cfg_.use_bx ? "BX" : "TX", hex4(cfg_.reply_option));
}

core::Status AuroraTracker::send(std::string_view wire) {
  port_.flush_input();  // stale bytes from a failed exchange corrupt the next reply (docs/protocols.md §4.1 item 1)
  framer_.clear();
  const auto w = port_.write({reinterpret_cast<const std::uint8_t*>(wire.data()), wire.size()});
  if (w.error) return port_io_error(port_, w.error);
  return {};
}

core::Result<AuroraTracker::RawReply> AuroraTracker::read_reply(int timeout_ms) {
  const std::int64_t deadline = clock_.now_ns() + std::int64_t{timeout_ms} * hal::kNsPerMs;
  for (;;) {
    const std::uint64_t crc_before = framer_.header_crc_errors(), resync_before = framer_.resyncs();
    const auto frame = framer_.next();
    counters_.crc_errors += framer_.header_crc_errors() - crc_before;
    if (frame.kind != ndi::ReplyFramer::Kind::none) {
      counters_.resyncs += framer_.resyncs() - resync_before;
      return RawReply{frame.kind == ndi::ReplyFramer::Kind::binary, frame.bytes};
    }
    const std::int64_t left_ns = deadline - clock_.now_ns();
    if (left_ns <= 0) {
      ++counters_.timeouts;
      return Error{ErrorKind::timeout, "no complete reply within " + std::to_string(timeout_ms) + " ms (" +
                                           std::to_string(framer_.pending()) + " bytes pending)"};
    }
    const auto space = framer_.free_space();
    counters_.resyncs += framer_.resyncs() - resync_before;
    const auto r = port_.read(space, std::chrono::milliseconds(std::max<std::int64_t>(1, left_ns / hal::kNsPerMs)));
    if (r.error) return port_io_error(port_, r.error);
    framer_.commit(r.bytes);
  }
}

core::Result<std::string> AuroraTracker::transact(std::string_view name, std::string_view params, int timeout_ms) {
  if (auto s = send(ndi::make_command(name, params)); !s) return s.error();
  auto r = read_reply(timeout_ms);
  if (!r) return r.error();
  if (r.value().binary) {
    ++counters_.malformed;
    return Error{ErrorKind::protocol, std::string(name) + ": binary reply to an ASCII command"};
  }
  const std::string_view line(reinterpret_cast<const char*>(r.value().bytes.data()), r.value().bytes.size());
  const auto checked = ndi::check_reply_line(line);
  if (checked.check != ndi::LineCheck::ok) {
    ++counters_.crc_errors;
    return Error{ErrorKind::garbled, std::string(name) + ": reply failed its CRC check"};
  }
  const auto kind = ndi::classify(checked.payload);
  if (kind.cls == ndi::ReplyClass::error) {
    ++counters_.device_errors;
    return Error{ErrorKind::device_error, device_error_message(name, params, kind.code), kind.code};
  }
  ++counters_.replies;
  return std::string(checked.payload);
}

core::Status AuroraTracker::initialise() {
  const std::uint64_t crc_before = counters_.crc_errors;
  auto init = transact("INIT", "", cfg_.probe_timeout_ms);
  if (init && ndi::classify(init.value()).cls == ndi::ReplyClass::okay) return {};
  if (!init && init.error().kind == ErrorKind::port_io) return init.error();
  if (!init && init.error().kind == ErrorKind::device_error && init.error().device_code != 0x0C) return init.error();
  // No (usable) answer at 9600: the device may be at another rate or busy. Serial break
  // resets it to 9600 8N1 and it announces RESET (docs/protocols.md §1.5).
  // Bytes that never formed a verified reply mean something answers, at another rate or in
  // another protocol.
  bool garbled = counters_.crc_errors > crc_before || framer_.pending() > 0;
  spdlog::info("aurora: no answer to INIT at 9600 baud; sending a serial break");
  port_.flush_input();
  framer_.clear();
  port_.send_break();
  bool reset = false;
  const std::int64_t deadline = clock_.now_ns() + std::int64_t{cfg_.reset_timeout_ms} * hal::kNsPerMs;
  while (!reset && clock_.now_ns() < deadline) {
    auto r = read_reply(static_cast<int>((deadline - clock_.now_ns()) / hal::kNsPerMs) + 1);
    if (!r) {
      if (r.error().kind == ErrorKind::port_io) return r.error();
      break;
    }
    if (r.value().binary) continue;
    const auto checked =
        ndi::check_reply_line({reinterpret_cast<const char*>(r.value().bytes.data()), r.value().bytes.size()});
    reset = checked.check == ndi::LineCheck::ok && ndi::classify(checked.payload).cls == ndi::ReplyClass::reset;
  }
  garbled = garbled || counters_.crc_errors > crc_before || framer_.pending() > 0;
  if (!reset) {
    if (garbled)
      return Error{ErrorKind::garbled, "replies on " + port_.path() +
                                           " do not decode at 9600 baud: another device is on this port, or "
                                           "the tracker is stuck at another rate (power-cycle it)"};
    return Error{ErrorKind::no_answer, "no NDI device answers on " + port_.path() +
                                           " (no reply to INIT or to a serial break): wrong port, or the "
                                           "Aurora is switched off"};
  }
  init = transact("INIT", "", cfg_.init_timeout_ms);
  if (!init) return init.error();
  return {};
}

core::Status AuroraTracker::change_baud() {
  if (cfg_.baud == 9600 && !cfg_.hardware_flow_control) return {};
  const int code = ndi_baud_code(cfg_.baud);
  if (code < 0)
    return Error{ErrorKind::unsupported, "the Aurora has no COMM code for " + std::to_string(cfg_.baud) +
                                             " baud (it takes 9600, 14400, 19200, 38400, 57600, 115200, "
                                             "230400, 921600, 1228739)"};
  const std::string params = std::string(1, "0123456789A"[code]) + "000" + (cfg_.hardware_flow_control ? "1" : "0");
  auto r = transact("COMM", params, cfg_.command_timeout_ms);
  if (!r) {
    if (r.error().device_code == 0x06)
      return Error{ErrorKind::unsupported,
                   "the Aurora refused " + std::to_string(cfg_.baud) +
                       " baud (COMM answered ERROR06): 230400 and 921600 need firmware 009 or later and "
                       "the USB link; try --baud 115200",
                   0x06};
    return r.error();
  }
  clock_.sleep_for_ns(std::int64_t{cfg_.comm_settle_ms} * hal::kNsPerMs);  // OKAY came at the old rate
  if (auto ec = port_.configure({cfg_.baud, cfg_.hardware_flow_control}))
    return Error{ErrorKind::unsupported, "the host serial driver of " + port_.path() + " cannot run at " +
                                             std::to_string(cfg_.baud) + " baud: " + ec.message()};
  auto confirm = transact("APIREV", "", cfg_.command_timeout_ms);
  if (!confirm)
    return Error{ErrorKind::garbled, "the Aurora accepted " + std::to_string(cfg_.baud) +
                                         " baud but does not answer at that rate (" + confirm.error().message +
                                         "); try a lower --baud"};
  return {};
}

core::Status AuroraTracker::setup_handles() {
  std::vector<ndi::PhsrEntry> list;
  auto phsr = [&](const char* option) -> core::Status {
    auto r = transact("PHSR", option, cfg_.command_timeout_ms);
    if (!r) return r.error();
    if (!ndi::parse_phsr(r.value(), list)) {
      ++counters_.malformed;
      return Error{ErrorKind::protocol, "PHSR:" + std::string(option) + " reply is not a handle list"};
    }
    return {};
  };
  std::vector<std::string> problems;
  if (auto s = phsr("01"); !s) return s;
  for (const auto& e : list) {
    if (auto r = transact("PHF", ndi::hex2(e.handle), cfg_.command_timeout_ms); !r) return r.error();
  }
  // Initialise until no uninitialised handle is left: a dual-5DOF splitter's second channel
  // only appears once the first is initialised (docs/protocols.md §1.13, §4.1 item 9).
  std::set<std::uint8_t> failed;
  for (int round = 0; round < 8; ++round) {
    if (auto s = phsr("02"); !s) return s;
    bool progressed = false;
    for (const auto& e : list) {
      if (failed.count(e.handle)) continue;
      auto r = transact("PINIT", ndi::hex2(e.handle), cfg_.init_timeout_ms);
      if (r) {
        progressed = true;
        continue;
      }
      if (r.error().kind != ErrorKind::device_error) return r.error();
      failed.insert(e.handle);
      std::string why = "port handle " + ndi::hex2(e.handle) + ": " + r.error().message;
      if (r.error().device_code == 0x13)
        why = "port handle " + ndi::hex2(e.handle) +
              ": the tool could not be initialised (PINIT ERROR13): its SROM is faulty or not programmed; "
              "load its tool definition (.rom) file";
      spdlog::warn("aurora: {}", why);
      problems.push_back(why);
    }
    if (!progressed) break;
  }
  if (auto s = phsr("03"); !s) return s;
  const auto to_enable = list;  // `list` is reused by the PHSR calls below
  for (const auto& e : to_enable) {
    const std::string h = ndi::hex2(e.handle);
    auto info = transact("PHINF", h + "0001", cfg_.command_timeout_ms);
    if (!info) return info.error();
    // Tracking priority from the main tool type (docs/protocols.md §1.8): 01 reference -> static, 03 button box.
    const std::string type = info.value().substr(0, 2);
    const char priority = type == "01" ? 'S' : type == "03" ? 'B' : 'D';
    auto r = transact("PENA", h + priority, cfg_.command_timeout_ms);
    if (!r) {
      if (r.error().kind != ErrorKind::device_error) return r.error();
      std::string why = "port handle " + h + ": " + r.error().message;
      if (r.error().device_code == 0x0D) why = "port handle " + h + ": no tool is assigned to it (PENA ERROR0D)";
      spdlog::warn("aurora: {}", why);
      problems.push_back(why);
    }
  }
  if (auto s = phsr("04"); !s) return s;
  enabled_handles_.clear();
  for (const auto& e : list) enabled_handles_.push_back(e.handle);
  if (enabled_handles_.size() > ndi::kMaxHandles)
    return Error{ErrorKind::unsupported, "more port handles enabled than lapnav tracks (16)"};
  if (enabled_handles_.empty()) {
    std::string m = "no tool could be enabled on " + port_.path();
    for (const auto& p : problems) m += "; " + p;
    if (problems.empty()) m += ": no sensor is plugged into the system control unit";
    return Error{ErrorKind::device_error, m};
  }
  spdlog::info("aurora: {} port handle(s) enabled", enabled_handles_.size());
  return {};
}

core::Status AuroraTracker::open() {
  tracking_ = false;
  if (auto s = open_serial_port(port_, {9600, false}); !s) return s;
  if (auto s = initialise(); !s) return s;
  if (auto ver = transact("VER", "4", cfg_.command_timeout_ms)) {
    firmware_ = ver.value().substr(0, ver.value().find('\n'));
    const auto tag = ver.value().find("Freeze Tag:");
    if (tag != std::string::npos) firmware_ += ", " + ver.value().substr(tag, ver.value().find('\n', tag) - tag);
    spdlog::info("aurora: {}", firmware_);
  } else if (ver.error().kind == ErrorKind::port_io) {
    return ver.error();
  }
  if (auto s = change_baud(); !s) return s;
  return setup_handles();
}

core::Status AuroraTracker::start() {
  auto r = transact("TSTART", "", cfg_.init_timeout_ms);
  if (!r) return r.error();
  tracking_ = true;
  have_frame_ = false;
  return {};
}

std::size_t AuroraTracker::to_samples(std::int64_t t_ns, const core::ClockMapping& sampled,
                                      std::span<core::ToolSample> out) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < reply_.count && n < out.size(); ++i) {
    const ndi::HandleRecord& r = reply_.handles[i];
    core::ToolSample& s = out[n++];
    s = core::ToolSample{};
    s.t_receive_ns = t_ns;
    s.t_sample_ns = sampled.t_sample_ns;
    s.clock_suspect = sampled.suspect;
    s.device_frame = r.frame;
    s.set_tool_name(ndi::hex2(r.handle));
    s.device_flags = r.port_status;
    switch (r.state) {
      case ndi::HandleState::valid:
        s.status = (r.port_status & ndi::kPortOutOfVolume)    ? core::ToolStatus::out_of_volume
                   : (r.port_status & ndi::kPortPartiallyOut) ? core::ToolStatus::partial
                                                              : core::ToolStatus::ok;
        break;
      case ndi::HandleState::missing:
      case ndi::HandleState::unoccupied: s.status = core::ToolStatus::missing; break;
      case ndi::HandleState::disabled: s.status = core::ToolStatus::disabled; break;
    }
    if (s.has_pose()) {
      s.has_position = s.has_orientation = true;
      s.position_mm = {r.t_mm[0], r.t_mm[1], r.t_mm[2]};
      s.orientation = Eigen::Quaterniond(r.q[0], r.q[1], r.q[2], r.q[3]);
      s.quality = r.rms;
    }
  }
  return n;
}

core::Result<std::size_t> AuroraTracker::read(std::span<core::ToolSample> out) {
  if (!tracking_) return core::invalid("aurora: read before start");
  if (resetup_) {  // a tool was plugged in or out: redo the handle setup (docs/protocols.md §4.1 item 8)
    resetup_ = false;
    spdlog::info("aurora: tool set changed; re-initialising port handles");
    if (auto r = transact("TSTOP", "", cfg_.command_timeout_ms); !r) return r.error();
    tracking_ = false;
    if (auto s = setup_handles(); !s) return s.error();
    if (auto s = start(); !s) return s.error();
  }
  if (auto s = send(poll_command_); !s) return s.error();
  // The reply's own time on the wire comes on top: a TX reply for three tools is ~250 bytes,
  // 260 ms at 9600 baud (generously, 100 bytes a handle).
  const std::size_t reply_bits = (32 + 100 * enabled_handles_.size()) * 10;
  const auto wire_ms =
      static_cast<int>(reply_bits * 1000 / static_cast<std::size_t>(std::max(port_.settings().baud, 1)));
  auto raw = read_reply(cfg_.tracking_timeout_ms + wire_ms);
  if (!raw) return raw.error();
  const std::int64_t t_ns = clock_.now_ns();
  // The device measured before it sent: take off the reply's time on the wire (10 bits a byte).
  const std::int64_t sent_ns =
      t_ns - static_cast<std::int64_t>(raw.value().bytes.size()) * 10 * hal::kNsPerS / port_.settings().baud;
  ndi::ParseError pe;
  if (raw.value().binary) {
    pe = ndi::parse_bx(raw.value().bytes, reply_, cfg_.reply_option);
  } else {
    const std::string_view line(reinterpret_cast<const char*>(raw.value().bytes.data()), raw.value().bytes.size());
    const auto checked = ndi::check_reply_line(line);
    if (checked.check != ndi::LineCheck::ok) {
      ++counters_.crc_errors;
      return Error{ErrorKind::protocol, "tracking reply failed its CRC check"};
    }
    const auto kind = ndi::classify(checked.payload);
    if (kind.cls == ndi::ReplyClass::error) {
      ++counters_.device_errors;
      return Error{ErrorKind::device_error, device_error_message(cfg_.use_bx ? "BX" : "TX", "", kind.code), kind.code};
    }
    pe = ndi::parse_tx(checked.payload, reply_, cfg_.reply_option);
  }
  if (pe != ndi::ParseError::ok) {
    ++(pe == ndi::ParseError::bad_body_crc || pe == ndi::ParseError::bad_header_crc ? counters_.crc_errors
                                                                                    : counters_.malformed);
    return Error{ErrorKind::protocol, std::string("tracking reply rejected: ") + std::string(ndi::to_string(pe))};
  }
  ++counters_.replies;
  if (reply_.system_status & (ndi::kSystemPortOccupied | ndi::kSystemPortUnoccupied)) resetup_ = true;
  // The reply's frame number: polls faster than the 40 Hz measurement rate see the same
  // frame again, and a late reply may be older. Serial-number arithmetic survives the wrap.
  std::uint32_t frame = 0;
  bool found = false;
  for (std::size_t i = 0; i < reply_.count && !found; ++i)
    if (reply_.handles[i].has_port_status) {
      frame = reply_.handles[i].frame;
      found = true;
    }
  if (found && have_frame_ && static_cast<std::int32_t>(frame - last_frame_) <= 0) {
    ++counters_.duplicates;
    return std::size_t{0};
  }
  if (found) {
    have_frame_ = true;
    last_frame_ = frame;
  }
  // Date the frame by the device's frame counter (docs/protocols.md §4.1 item 15), not by its arrival.
  core::ClockMapping sampled{sent_ns, false};
  if (found) sampled = device_clock_.add(frame_ticks_.unwrap(frame), sent_ns);
  counters_.clock_suspect += sampled.suspect;
  const std::size_t n = to_samples(t_ns, sampled, out);
  counters_.samples += n;
  return n;
}

void AuroraTracker::stop() {
  if (!port_.is_open()) return;
  if (tracking_) (void)transact("TSTOP", "", cfg_.command_timeout_ms);
  tracking_ = false;
  // Leave the device at 9600 so the next session needs no break (docs/protocols.md §1.6).
  if (port_.settings().baud != 9600 && transact("COMM", "00000", cfg_.command_timeout_ms)) {
    clock_.sleep_for_ns(std::int64_t{cfg_.comm_settle_ms} * hal::kNsPerMs);
  }
  port_.close();
}

}  // namespace lapnav::emtracker
