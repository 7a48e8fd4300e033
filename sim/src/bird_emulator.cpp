#include "lapnav/sim/bird_emulator.hpp"

#include <algorithm>

namespace lapnav::sim {
namespace bird = emtracker::bird;

BirdEmulator::BirdEmulator(const hal::Clock& clock, BirdEmulatorConfig config)
    : SerialDeviceEmulator(clock, config.faults, config.seed, config.link),
      cfg_(config),
      trajectory_(config.seed, std::clamp(config.birds, 1, 14), config.jitter) {
  cfg_.birds = std::clamp(cfg_.birds, 1, 14);
  reset_state();
}

void BirdEmulator::reset_state() {
  format_.fill(bird::RecordFormat::position_angles);  // the power-up format
  sent_.fill(0);
  group_mode_ = button_mode_ = streaming_ = false;
  cmd_.clear();
  target_ = 0;
  error_code_ = 0;
}

void BirdEmulator::on_power_cycle() { reset_state(); }

void BirdEmulator::on_rts(bool asserted) {
  held_in_reset_ = asserted;
  if (asserted) reset_state();
}

Pose BirdEmulator::reported_pose(int address, std::uint32_t index) const {
  return trajectory_.measured(address - 1, index, index / cfg_.rate_hz);
}

// Bytes a command takes, from its first byte (and parameter number for CHANGE VALUE).
std::size_t BirdEmulator::command_length(const std::vector<std::uint8_t>& c) const {
  switch (c[0]) {
    case 'O': return 2;
    case 'L': return 3;
    case 'M': return 2;
    case 'A': return 3;
    case '0': return 2;
    case 'P': {
      if (c.size() < 2) return 2;
      switch (c[1]) {
        case 3:
        case 4:
        case 6:
        case 7:
        case 22:
        case 32: return 4;  // one word
        case 8:
        case 9:
        case 11:
        case 14:
        case 17:
        case 18:
        case 20:
        case 35:
        case 50: return 3;
        default: return 2;
      }
    }
    default: return 1;
  }
}

void BirdEmulator::on_bytes(std::span<const std::uint8_t> bytes) {
  if (held_in_reset_) return;
  for (std::uint8_t b : bytes) {
    if (cmd_.empty() && b >= 0xF1 && b <= 0xFE) {  // RS232 TO FBB: the next command is for bird b-0xF0
      target_ = b - 0xF0;
      continue;
    }
    cmd_.push_back(b);
    if (cmd_.size() < command_length(cmd_)) continue;
    execute(cmd_, target_ == 0 ? 1 : target_);
    cmd_.clear();
    target_ = 0;
  }
}

void BirdEmulator::execute(const std::vector<std::uint8_t>& c, int address) {
  const bool known_bird = address >= 1 && address <= cfg_.birds;
  if (const auto f = bird::format_from_byte(c[0])) {
    if (known_bird) format_[static_cast<std::size_t>(address)] = *f;
    return;
  }
  switch (c[0]) {
    case '@':
      streaming_ = true;
      stream_t0_ns_ = clock_.now_ns();
      frames_streamed_ = 0;
      tracking_started(stream_t0_ns_);
      return;
    case 'B':
      if (streaming_) {  // POINT ends a stream
        streaming_ = false;
        return;
      }
      tracking_started(clock_.now_ns());
      emit_frame();
      return;
    case '?': streaming_ = false; return;
    case 'M': button_mode_ = c[1] == 1; return;
    case 'O': {
      std::vector<std::uint8_t> r;
      switch (c[1]) {
        case 0:
          r = {static_cast<std::uint8_t>(streaming_ ? 1 : 0), static_cast<std::uint8_t>(address == 1 ? 0xC0 : 0x40)};
          break;
        case 1: r = {3, 67}; break;  // revision 3.67
        case 3: r = {static_cast<std::uint8_t>(cfg_.extended_range ? 1 : 0), 0}; break;
        case 10:
          r = {error_code_};
          error_code_ = 0;
          break;
        case 15: {
          const std::string m = "MINIBIRD  ";
          r.assign(m.begin(), m.end());
          break;
        }
        case 22: r = {0, 0}; break;
        case 35: r = {static_cast<std::uint8_t>(group_mode_)}; break;
        case 36:
          r.assign(14, 0);
          for (int a = 1; a <= cfg_.birds; ++a) r[static_cast<std::size_t>(a - 1)] = 0x80 | 0x40 | 0x20;
          break;
        default: error_code_ = 6; return;  // invalid RS-232 command
      }
      send(r);
      return;
    }
    case 'P':
      if (c[1] == 35) group_mode_ = c[2] == 1;
      return;         // others (auto-config, hemisphere, filters) accepted without effect
    default: return;  // L, F, G, /, sync, XON/XOFF: nothing to model
  }
}

void BirdEmulator::emit_record(int address) {
  const auto a = static_cast<std::size_t>(address);
  const bird::RecordLayout layout{format_[a], button_mode_, group_mode_};
  const std::uint32_t index = sent_[a]++;
  const Pose p = cfg_.motion ? trajectory_.jittered(address - 1, index, cfg_.motion(address - 1, clock_.now_ns()))
                             : reported_pose(address, index);
  bird::BirdRecord rec;
  rec.position_mm = p.position_mm;
  rec.orientation = p.orientation;
  rec.address = static_cast<std::uint8_t>(address);
  const auto wire = bird::encode_record(rec, layout, bird::full_scale_mm(cfg_.extended_range));
  std::vector<std::uint8_t> bytes(wire.begin(), wire.begin() + static_cast<long>(layout.bytes()));
  if (chance(faults_.drop)) bytes.erase(bytes.begin() + static_cast<long>(random_u64() % bytes.size()));
  if (chance(faults_.garbage)) {
    std::vector<std::uint8_t> junk(3 + random_u64() % 20);
    for (auto& b : junk) b = static_cast<std::uint8_t>(random_u64());
    bytes.insert(bytes.begin(), junk.begin(), junk.end());
  }
  send(bytes);
}

void BirdEmulator::emit_frame() {
  if (group_mode_) {
    for (int a = 1; a <= cfg_.birds; ++a) emit_record(a);
  } else {
    emit_record(1);
  }
}

void BirdEmulator::on_tick(std::int64_t now_ns) {
  if (!streaming_) return;
  const auto due =
      static_cast<std::uint64_t>(static_cast<double>(now_ns - stream_t0_ns_) / hal::kNsPerS * cfg_.rate_hz);
  while (frames_streamed_ < due) {
    ++frames_streamed_;
    emit_frame();
  }
}

}  // namespace lapnav::sim
