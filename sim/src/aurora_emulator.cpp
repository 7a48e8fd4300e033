#include "lapnav/sim/aurora_emulator.hpp"

#include <cmath>

#include "lapnav/emtracker/ndi_codec.hpp"

namespace lapnav::sim {
namespace ndi = emtracker::ndi;

AuroraEmulator::AuroraEmulator(const hal::Clock& clock, AuroraEmulatorConfig config)
    : SerialDeviceEmulator(clock, config.faults, config.seed, config.link),
      cfg_(config),
      trajectory_(config.seed, config.tools + (config.dual_5dof ? 2 : 0) + (config.hot_plug_s > 0 ? 1 : 0),
                  config.jitter) {
  reset_state();
  baud_ = cfg_.initial_baud;
  frame0_ = cfg_.first_frame;
}

void AuroraEmulator::reset_state() {
  handles_.clear();
  for (int i = 0; i < cfg_.tools; ++i) handles_.push_back({static_cast<std::uint8_t>(0x0A + i), i, false, true});
  if (cfg_.dual_5dof) {
    const auto base = static_cast<std::uint8_t>(0x0A + cfg_.tools);
    handles_.push_back({base, cfg_.tools, true, true});
    handles_.push_back({static_cast<std::uint8_t>(base + 1), cfg_.tools + 1, true, false});
  }
  if (cfg_.hot_plug_s > 0) {  // present from hot_plug_s on
    const int tool = static_cast<int>(handles_.size());
    handles_.push_back({static_cast<std::uint8_t>(0x0A + tool), tool, false, false});
  }
  hot_plug_announced_ = false;
  baud_ = 9600;
  pending_baud_ = 0;
  initialized_ = tracking_ = false;
  line_.clear();
  late_bytes_.clear();
}

void AuroraEmulator::on_power_cycle() { reset_state(); }

void AuroraEmulator::on_break() {
  reset_state();
  reply("RESET");
}

AuroraEmulator::Handle* AuroraEmulator::find(std::uint8_t id) {
  for (auto& h : handles_)
    if (h.id == id && h.visible) return &h;
  return nullptr;
}

std::optional<Pose> AuroraEmulator::reported_pose(std::uint8_t handle, std::uint32_t frame) const {
  // Handles 0A, 0B, ... are the 6DOF tools in order, the two splitter channels, the hot-plugged tool.
  const int tool = handle - 0x0A;
  if (tool < 0 || tool >= trajectory_.tools()) return std::nullopt;
  const double t = static_cast<std::uint32_t>(frame - cfg_.first_frame) / cfg_.frame_rate_hz;
  Pose p = trajectory_.measured(tool, frame, t);
  if (cfg_.dual_5dof && tool >= cfg_.tools && tool < cfg_.tools + 2) {
    // A single coil has no roll: the minimal rotation taking z to the coil axis, whose z
    // component is 0, as the recorded 5DOF Aurora tool shows (qz = 0 in every TX reply).
    const Eigen::Vector3d axis = p.orientation * Eigen::Vector3d::UnitZ();
    p.orientation = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis);
    if (p.orientation.w() < 0) p.orientation.coeffs() = -p.orientation.coeffs();
  }
  return p;
}

Pose AuroraEmulator::pose_of(const Handle& h, std::uint32_t frame) const {
  if (!cfg_.motion) return *reported_pose(h.id, frame);
  const auto t_frame_ns =
      t0_ns_ + static_cast<std::int64_t>(static_cast<double>(frame - frame0_) * hal::kNsPerS / cfg_.frame_rate_hz);
  return trajectory_.jittered(h.tool, frame, cfg_.motion(h.tool, t_frame_ns));
}

void AuroraEmulator::reply(std::string_view payload) { send(ndi::make_reply(payload)); }

void AuroraEmulator::on_bytes(std::span<const std::uint8_t> bytes) {
  for (std::uint8_t b : bytes) {
    if (b == '\r') {
      handle_command(line_);
      line_.clear();
    } else if (line_.size() < 512) {
      line_ += static_cast<char>(b);
    }
  }
}

void AuroraEmulator::on_tick(std::int64_t now_ns) {
  if (!late_bytes_.empty() && now_ns >= late_due_ns_) {
    send(late_bytes_);
    late_bytes_.clear();
  }
}

void AuroraEmulator::handle_command(const std::string& line) {
  std::string name, params;
  const std::size_t colon = line.find(':');
  if (colon != std::string::npos) {
    // Colon form: CRC over NAME: and the parameters (docs/protocols.md §1.2); a bad one is ERROR04.
    if (line.size() < colon + 5) return reply("ERROR03");
    std::uint32_t crc = 0;
    const std::string body = line.substr(0, line.size() - 4);
    if (!ndi::parse_hex(line.substr(line.size() - 4), crc) || crc != ndi::crc16(body)) return reply("ERROR04");
    name = line.substr(0, colon);
    params = body.substr(colon + 1);
  } else {
    const std::size_t sp = line.find(' ');
    name = line.substr(0, sp);
    params = sp == std::string::npos ? "" : line.substr(sp + 1);
  }
  auto handle_param = [&](std::size_t at) -> Handle* {
    std::uint32_t id = 0;
    return params.size() >= at + 2 && ndi::parse_hex(params.substr(at, 2), id) ? find(static_cast<std::uint8_t>(id))
                                                                               : nullptr;
  };
  const bool setup_only = name == "PHSR" || name == "PINIT" || name == "PENA" || name == "PHINF" || name == "PHF" ||
                          name == "COMM" || name == "PDIS";
  if (name == "INIT") {
    initialized_ = true;
    return reply("OKAY");
  }
  if (name == "VER")
    return reply(
        "Aurora Control Firmware\nNDI S/N: SIM-00001\nFreeze Tag: AURORA Rev 008 (lapnav emulator)\n"
        "(C) lapnav simulator\n");
  if (name == "APIREV") return reply("D.001.006");
  if (name == "BEEP") return reply("1");
  if (!initialized_) return reply("ERROR10");
  if (tracking_ && setup_only) return reply("ERROR0C");
  if (name == "COMM") {
    static constexpr int kRates[] = {9600, 14400, 19200, 38400, 57600, 115200, 921600, 1228739};
    if (params.size() != 5) return reply("ERROR07");
    const char b = params[0];
    const int rate = b >= '0' && b <= '7' ? kRates[b - '0'] : b == 'A' ? 230400 : 0;
    if (rate == 0 || rate > cfg_.max_baud || params.substr(1, 3) != "000") return reply("ERROR06");
    pending_baud_ = rate;
    reply("OKAY");  // at the old rate; the new one applies from the next byte
    baud_ = pending_baud_;
    return;
  }
  if (name == "PHSR") {
    const std::string opt = params.empty() ? "00" : params;
    std::string list;
    int n = 0;
    for (const auto& h : handles_) {
      if (!h.visible) continue;
      const bool take = opt == "00" || (opt == "02" && !h.initialized) ||
                        (opt == "03" && h.initialized && !h.enabled) || (opt == "04" && h.enabled);
      if (!take) continue;
      const unsigned status = 0x01 | (h.initialized ? 0x10 : 0) | (h.enabled ? 0x20 : 0);
      list += ndi::hex2(h.id) + "0" + ndi::hex2(status);
      ++n;
    }
    return reply(ndi::hex2(static_cast<unsigned>(n)) + list);
  }
  if (name == "PHF") return handle_param(0) ? reply("OKAY") : reply("ERROR08");
  if (name == "PINIT") {
    Handle* h = handle_param(0);
    if (!h) return reply("ERROR08");
    if (faults_.no_srom_handle && *faults_.no_srom_handle == h->id) return reply("ERROR13");
    h->initialized = true;
    for (auto& other : handles_)  // the splitter's second channel shows up now (docs/protocols.md §1.13)
      if (other.five_dof && other.id == h->id + 1) other.visible = true;
    return reply("OKAY");
  }
  if (name == "PHINF") {
    Handle* h = handle_param(0);
    if (!h) return reply("ERROR08");
    const unsigned status = 0x01 | (h->initialized ? 0x10 : 0) | (h->enabled ? 0x20 : 0);
    return reply(std::string("0B") + "00" + "00" + "00" + "NDI         " + "001" + "SIM000" + ndi::hex2(h->id) +
                 ndi::hex2(status));
  }
  if (name == "PENA") {
    Handle* h = handle_param(0);
    if (!h) return reply("ERROR08");
    if (!h->initialized) return reply("ERROR0E");
    if (params.size() != 3 || (params[2] != 'S' && params[2] != 'D' && params[2] != 'B')) return reply("ERROR09");
    if (faults_.no_tool_handle && *faults_.no_tool_handle == h->id) return reply("ERROR0D");
    h->enabled = true;
    return reply("OKAY");
  }
  if (name == "PDIS") {
    Handle* h = handle_param(0);
    if (!h) return reply("ERROR08");
    h->enabled = false;
    return reply("OKAY");
  }
  if (name == "TSTART") {
    tracking_ = true;
    t0_ns_ = clock_.now_ns();
    if (params == "80") frame0_ = 0;
    tracking_started(t0_ns_);
    return reply("OKAY");
  }
  if (name == "TSTOP") {
    if (tracking_) {
      frame0_ += static_cast<std::uint32_t>(static_cast<double>(clock_.now_ns() - t0_ns_) / hal::kNsPerS *
                                            cfg_.frame_rate_hz) +
                 1;
    }
    tracking_ = false;
    return reply("OKAY");
  }
  if (name == "TX" || name == "BX") {
    if (!tracking_) return reply("ERROR0C");
    std::uint32_t option = 0x0001;
    if (!params.empty() && !ndi::parse_hex(params, option)) return reply("ERROR07");
    return tracking_reply(name == "BX", static_cast<std::uint16_t>(option));
  }
  reply("ERROR01");
}

void AuroraEmulator::tracking_reply(bool binary, std::uint16_t option) {
  if (chance(faults_.drop)) return;
  const std::int64_t now = clock_.now_ns();
  const double t = tracking_seconds(now);
  if (chance(faults_.error)) return reply("ERROR05");
  const auto frame =
      frame0_ + static_cast<std::uint32_t>(static_cast<double>(now - t0_ns_) / hal::kNsPerS * cfg_.frame_rate_hz);
  ndi::TrackingReply r;
  if (cfg_.hot_plug_s > 0 && !hot_plug_announced_ && t >= cfg_.hot_plug_s) {
    handles_.back().visible = true;  // plugged in: occupied, not yet initialised
    hot_plug_announced_ = true;
    r.system_status |= ndi::kSystemPortOccupied;
  }
  for (const auto& h : handles_) {
    if (!h.enabled || r.count == ndi::kMaxHandles) continue;
    ndi::HandleRecord rec;
    rec.handle = h.id;
    rec.frame = frame;
    rec.has_port_status = true;
    rec.port_status = ndi::kPortOccupied | ndi::kPortInitialized | ndi::kPortEnabled;
    const bool first = h.tool == 0;
    const bool oov = first && faults_.out_of_volume && faults_.out_of_volume->active(t);
    const bool partial = first && faults_.partial && faults_.partial->active(t);
    if (oov) rec.port_status |= ndi::kPortOutOfVolume;
    if (partial) rec.port_status |= ndi::kPortPartiallyOut;
    // Out-of-volume tools carry a transform only with option 0x0800 (docs/protocols.md §1.10).
    const bool missing = (first && faults_.missing && faults_.missing->active(t)) || (oov && !(option & 0x0800));
    if (missing) {
      rec.state = ndi::HandleState::missing;
    } else {
      Pose p = pose_of(h, frame);
      if (first && chance(faults_.jump)) {  // a distortion spike: 10 mm off, this reply only
        const Eigen::Vector3d d(gaussian(cfg_.seed, 11, frame, 0), gaussian(cfg_.seed, 11, frame, 1),
                                gaussian(cfg_.seed, 11, frame, 2));
        p.position_mm += 10 * d.normalized();
      }
      rec.state = ndi::HandleState::valid;
      rec.has_transform = true;
      rec.q = {p.orientation.w(), p.orientation.x(), p.orientation.y(), p.orientation.z()};
      rec.t_mm = {p.position_mm.x(), p.position_mm.y(), p.position_mm.z()};
      rec.rms = 0.05 + 0.02 * std::abs(gaussian(cfg_.seed, 9, frame, h.id));
    }
    r.handles[r.count++] = rec;
  }
  std::vector<std::uint8_t> bytes;
  if (binary) {
    bytes = ndi::encode_bx(r);
  } else {
    const std::string s = ndi::make_reply(ndi::encode_tx_payload(r));
    bytes.assign(s.begin(), s.end());
  }
  if (chance(faults_.crc)) {  // one byte changed after the CRC was computed
    const std::size_t i = binary ? 6 + random_u64() % (bytes.size() - 8) : random_u64() % (bytes.size() - 5);
    bytes[i] = static_cast<std::uint8_t>(bytes[i] ^ (1u << (random_u64() % 7)));
    if (!binary && bytes[i] == '\r') bytes[i] = 'X';
  }
  if (chance(faults_.garbage)) {
    std::vector<std::uint8_t> junk(4 + random_u64() % 28);
    for (auto& b : junk) b = static_cast<std::uint8_t>(random_u64());
    bytes.insert(bytes.begin(), junk.begin(), junk.end());
  }
  if (chance(faults_.late)) {
    late_bytes_ = std::move(bytes);
    late_due_ns_ = now + static_cast<std::int64_t>(cfg_.late_reply_ms * hal::kNsPerMs);
    return;
  }
  send(bytes);
}

}  // namespace lapnav::sim
