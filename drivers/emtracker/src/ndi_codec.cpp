#include "lapnav/emtracker/ndi_codec.hpp"

#include <cmath>
#include <cstring>

namespace lapnav::emtracker::ndi {
namespace {

// CRC-16/ARC by slicing-by-8 (Intel's method for reflected CRCs): table k holds the CRC of
// a byte followed by k zero bytes, so eight input bytes are folded in with eight lookups.
// A verifying parser runs the CRC over every byte, so this is the floor of its cost.
using CrcTables = std::array<std::array<std::uint16_t, 256>, 8>;
constexpr CrcTables make_crc_tables() {
  CrcTables t{};
  for (unsigned i = 0; i < 256; ++i) {
    std::uint16_t crc = static_cast<std::uint16_t>(i);
    for (int bit = 0; bit < 8; ++bit)
      crc = (crc & 1) ? static_cast<std::uint16_t>((crc >> 1) ^ 0xA001) : static_cast<std::uint16_t>(crc >> 1);
    t[0][i] = crc;
  }
  for (unsigned k = 1; k < 8; ++k)
    for (unsigned i = 0; i < 256; ++i)
      t[k][i] = static_cast<std::uint16_t>((t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xFF]);
  return t;
}
constexpr CrcTables kCrc = make_crc_tables();

constexpr char kHexDigits[] = "0123456789ABCDEF";

std::string hex4(unsigned v) {
  return {kHexDigits[(v >> 12) & 15], kHexDigits[(v >> 8) & 15], kHexDigits[(v >> 4) & 15], kHexDigits[v & 15]};
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

// Fixed-width signed decimal with implied decimal point: sign char then `digits` digits.
bool parse_signed(std::string_view s, std::size_t digits, double scale, double& out) {
  if (s.size() < digits + 1 || (s[0] != '+' && s[0] != '-')) return false;
  long v = 0;
  for (std::size_t i = 1; i <= digits; ++i) {
    if (s[i] < '0' || s[i] > '9') return false;
    v = v * 10 + (s[i] - '0');
  }
  out = (s[0] == '-' ? -1.0 : 1.0) * static_cast<double>(v) * scale;
  return true;
}

void append_signed(std::string& s, double value, std::size_t digits, double scale) {
  long v = std::lround(std::abs(value) / scale);
  const long max = static_cast<long>(std::pow(10.0, static_cast<double>(digits))) - 1;
  if (v > max) v = max;
  s += value < 0 && v != 0 ? '-' : '+';
  std::string d = std::to_string(v);
  s.append(digits - d.size(), '0');
  s += d;
}

// Wire quaternions are rounded to 1e-4 per component (TX) or float32 (BX); anything further
// from unit than that is not a rotation the device sent.
bool normalise(std::array<double, 4>& q) {
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(std::abs(n - 1.0) < 2e-3)) return false;
  for (double& c : q) c /= n;
  return true;
}

std::uint16_t le16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
std::uint32_t le32(const std::uint8_t* p) {
  return std::uint32_t{p[0]} | (std::uint32_t{p[1]} << 8) | (std::uint32_t{p[2]} << 16) |
         (std::uint32_t{p[3]} << 24);  // unsigned assembly: the ndicapi sign bug, docs/protocols.md §4.1 item 4
}
float lef32(const std::uint8_t* p) {
  const std::uint32_t bits = le32(p);
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}
void put16(std::vector<std::uint8_t>& v, unsigned x) {
  v.push_back(static_cast<std::uint8_t>(x & 0xFF));
  v.push_back(static_cast<std::uint8_t>((x >> 8) & 0xFF));
}
void put32(std::vector<std::uint8_t>& v, std::uint32_t x) {
  put16(v, x & 0xFFFF);
  put16(v, x >> 16);
}
void putf(std::vector<std::uint8_t>& v, double d) {
  const float f = static_cast<float>(d);
  std::uint32_t bits;
  std::memcpy(&bits, &f, sizeof bits);
  put32(v, bits);
}

}  // namespace

std::uint16_t crc16(std::span<const std::uint8_t> bytes, std::uint16_t crc) {
  const std::uint8_t* p = bytes.data();
  std::size_t n = bytes.size();
  for (; n >= 8; n -= 8, p += 8) {
    const unsigned lo = (crc ^ p[0]) & 0xFF, hi = ((crc >> 8) ^ p[1]) & 0xFF;
    crc = static_cast<std::uint16_t>(kCrc[7][lo] ^ kCrc[6][hi] ^ kCrc[5][p[2]] ^ kCrc[4][p[3]] ^ kCrc[3][p[4]] ^
                                     kCrc[2][p[5]] ^ kCrc[1][p[6]] ^ kCrc[0][p[7]]);
  }
  for (; n > 0; --n, ++p) crc = static_cast<std::uint16_t>((crc >> 8) ^ kCrc[0][(crc ^ *p) & 0xFF]);
  return crc;
}

std::uint16_t crc16(std::string_view text, std::uint16_t crc) {
  return crc16({reinterpret_cast<const std::uint8_t*>(text.data()), text.size()}, crc);
}

bool parse_hex(std::string_view text, std::uint32_t& value) {
  if (text.empty() || text.size() > 8) return false;
  value = 0;
  for (char c : text) {
    const int h = hex_value(c);
    if (h < 0) return false;
    value = (value << 4) | static_cast<std::uint32_t>(h);
  }
  return true;
}

std::string hex2(unsigned value) { return {kHexDigits[(value >> 4) & 15], kHexDigits[value & 15]}; }

std::string make_command(std::string_view name, std::string_view params) {
  std::string cmd;
  cmd.reserve(name.size() + params.size() + 6);
  cmd.append(name).append(":").append(params);
  cmd += hex4(crc16(cmd));
  cmd += '\r';
  return cmd;
}

CheckedLine check_reply_line(std::string_view line) {
  if (line.size() < 5) return {LineCheck::too_short, {}};  // at least 1 payload char + CRC
  const std::string_view payload = line.substr(0, line.size() - 4);
  std::uint32_t crc = 0;
  if (!parse_hex(line.substr(line.size() - 4), crc)) return {LineCheck::bad_crc_digits, {}};
  if (crc != crc16(payload)) return {LineCheck::bad_crc, {}};
  return {LineCheck::ok, payload};
}

std::string make_reply(std::string_view payload) {
  std::string r(payload);
  r += hex4(crc16(payload));
  r += '\r';
  return r;
}

ReplyKind classify(std::string_view payload) {
  auto code_at = [&](std::size_t pos) {
    std::uint32_t v = 0;
    return payload.size() >= pos + 2 && parse_hex(payload.substr(pos, 2), v) ? static_cast<int>(v) : -1;
  };
  if (payload == "OKAY") return {ReplyClass::okay, -1};
  if (payload == "RESET") return {ReplyClass::reset, -1};
  if (payload.size() == 7 && payload.substr(0, 5) == "ERROR") return {ReplyClass::error, code_at(5)};
  if (payload.substr(0, 7) == "WARNING" && payload.size() <= 9) return {ReplyClass::warning, code_at(7)};
  return {ReplyClass::data, -1};
}

std::string_view error_meaning(int code) {
  switch (code) {
    case 0x01: return "invalid command";
    case 0x02: return "command too long";
    case 0x03: return "command too short";
    case 0x04: return "invalid CRC calculated for command";
    case 0x05: return "command timed out inside the device";
    case 0x06: return "bad COMM settings: the device refused the new serial parameters";
    case 0x07: return "incorrect number of parameters";
    case 0x08: return "invalid port handle";
    case 0x09: return "invalid mode or tracking priority";
    case 0x0A: return "invalid LED";
    case 0x0B: return "invalid LED state";
    case 0x0C: return "command invalid in the current mode";
    case 0x0D: return "no tool assigned to the port handle";
    case 0x0E: return "port handle not initialized";
    case 0x0F: return "port handle not enabled";
    case 0x10: return "system not initialized";
    case 0x11: return "unable to stop tracking";
    case 0x12: return "unable to start tracking";
    case 0x13: return "unable to initialize the tool: SROM fault or no SROM programmed";
    case 0x14: return "invalid position-sensor characterization parameters";
    case 0x15: return "unable to initialize the system";
    case 0x16: return "unable to start diagnostic mode";
    case 0x17: return "unable to stop diagnostic mode";
    case 0x19: return "unable to read firmware version";
    case 0x1A: return "internal system error";
    case 0x1E: return "unable to read SROM";
    case 0x1F: return "unable to write SROM";
    case 0x21: return "error performing tool current test";
    case 0x23: return "command parameter out of range";
    case 0x28: return "too many tools enabled";
    case 0x2A: return "no memory available";
    case 0x2B: return "port handle not allocated";
    case 0x2C: return "port handle has become unoccupied";
    case 0x2D: return "no more port handles";
    case 0x2E: return "incompatible firmware versions";
    case 0x2F: return "invalid port description";
    case 0x30: return "port already has a handle";
    case 0x32: return "invalid operation for the device or port handle";
    case 0x33: return "feature unavailable";
    case 0x42: return "required device not connected";
    default: return "unknown error code";
  }
}

std::string_view to_string(ParseError e) {
  switch (e) {
    case ParseError::ok: return "ok";
    case ParseError::bad_count: return "bad handle count";
    case ParseError::truncated: return "truncated";
    case ParseError::bad_field: return "bad field";
    case ParseError::bad_quaternion: return "non-unit quaternion";
    case ParseError::missing_lf: return "missing LF";
    case ParseError::trailing_bytes: return "trailing bytes";
    case ParseError::bad_start: return "bad start sequence";
    case ParseError::bad_header_crc: return "bad header CRC";
    case ParseError::bad_body_crc: return "bad body CRC";
    case ParseError::bad_handle_status: return "bad handle status";
    case ParseError::non_finite: return "non-finite value";
    case ParseError::unsupported_option: return "unsupported reply option";
  }
  return "?";
}

namespace {
constexpr std::uint16_t kKnownOptions = 0x0001 | 0x0002 | 0x0004 | 0x0800 | 0x1000;

// TX blocks after the 0x0001 one, within one handle record (up to its LF).
bool skip_tx_handle_blocks(std::string_view& rest, std::uint16_t option) {
  if (option & 0x0002) {
    if (rest.size() < 22) return false;
    rest.remove_prefix(22);
  }
  if (option & 0x0004) {
    std::uint32_t status = 0;
    if (rest.size() < 2 || !parse_hex(rest.substr(0, 2), status)) return false;
    const std::size_t n = (status & 1) ? 2 + 21 : 2;
    if (rest.size() < n) return false;
    rest.remove_prefix(n);
  }
  return true;
}
}  // namespace

ParseError parse_tx(std::string_view p, TrackingReply& out, std::uint16_t option) {
  out.count = 0;
  if (option & ~kKnownOptions) return ParseError::unsupported_option;
  std::uint32_t count = 0;
  if (p.size() < 2 || !parse_hex(p.substr(0, 2), count) || count > kMaxHandles) return ParseError::bad_count;
  std::size_t pos = 2;
  for (std::uint32_t i = 0; i < count; ++i) {
    HandleRecord r{};
    std::uint32_t handle = 0;
    if (p.size() < pos + 2) return ParseError::truncated;
    if (!parse_hex(p.substr(pos, 2), handle)) return ParseError::bad_field;
    r.handle = static_cast<std::uint8_t>(handle);
    pos += 2;
    const std::size_t lf = p.find('\n', pos);
    if (lf == std::string_view::npos) return ParseError::missing_lf;
    std::string_view rec = p.substr(pos, lf - pos);
    pos = lf + 1;
    if (rec.substr(0, 8) == "DISABLED") {  // nothing, or port status + frame, follows (docs/protocols.md §1.10 note)
      r.state = HandleState::disabled;
      rec.remove_prefix(8);
      if (rec.size() == 16 && parse_hex(rec.substr(0, 8), r.port_status) && parse_hex(rec.substr(8, 8), r.frame)) {
        r.has_port_status = true;
      } else if (!rec.empty()) {
        return ParseError::bad_field;
      }
      out.handles[out.count++] = r;
      continue;
    }
    if (option & 0x0001) {
      std::size_t tail = 0;
      const char c = rec.empty() ? '\0' : rec[0];
      if (c == '+' || c == '-') {
        if (rec.size() < 51) return ParseError::truncated;
        for (int k = 0; k < 4; ++k)
          if (!parse_signed(rec.substr(6 * k), 5, 1e-4, r.q[k])) return ParseError::bad_field;
        for (int k = 0; k < 3; ++k)
          if (!parse_signed(rec.substr(24 + 7 * k), 6, 0.01, r.t_mm[k])) return ParseError::bad_field;
        if (!parse_signed(rec.substr(45), 5, 1e-4, r.rms)) return ParseError::bad_field;
        if (!normalise(r.q)) return ParseError::bad_quaternion;
        r.state = HandleState::valid;
        r.has_transform = true;
        tail = 51;
      } else if (rec.substr(0, 7) == "MISSING") {
        r.state = HandleState::missing;
        tail = 7;
      } else if (rec.substr(0, 10) == "UNOCCUPIED") {
        r.state = HandleState::unoccupied;
        tail = 10;
      } else {
        return ParseError::bad_field;
      }
      rec.remove_prefix(tail);
      if (rec.size() < 16) return ParseError::truncated;
      if (!parse_hex(rec.substr(0, 8), r.port_status) || !parse_hex(rec.substr(8, 8), r.frame))
        return ParseError::bad_field;
      r.has_port_status = true;
      rec.remove_prefix(16);
    }
    if (!skip_tx_handle_blocks(rec, option)) return ParseError::truncated;
    if (!rec.empty()) return ParseError::bad_field;
    out.handles[out.count++] = r;
  }
  if (option & 0x1000) {  // passive strays
    std::uint32_t n = 0;
    if (p.size() < pos + 2 || !parse_hex(p.substr(pos, 2), n)) return ParseError::truncated;
    pos += 2 + (n + 3) / 4 + 21 * std::size_t{n};
    if (p.size() < pos) return ParseError::truncated;
  }
  std::uint32_t sys = 0;
  if (p.size() < pos + 4) return ParseError::truncated;
  if (!parse_hex(p.substr(pos, 4), sys)) return ParseError::bad_field;
  if (p.size() != pos + 4) return ParseError::trailing_bytes;
  out.system_status = static_cast<std::uint16_t>(sys);
  return ParseError::ok;
}

std::size_t bx_total_size(std::span<const std::uint8_t> h) {
  if (h.size() < kBxHeaderSize || h[0] != 0xC4 || h[1] != 0xA5) return 0;
  if (crc16(h.first(4)) != le16(h.data() + 4)) return 0;
  return std::size_t{le16(h.data() + 2)} + 8;
}

ParseError parse_bx(std::span<const std::uint8_t> b, TrackingReply& out, std::uint16_t option) {
  out.count = 0;
  if (option & ~kKnownOptions) return ParseError::unsupported_option;
  if (b.size() < 2 || b[0] != 0xC4 || b[1] != 0xA5) return ParseError::bad_start;
  if (b.size() < kBxHeaderSize) return ParseError::truncated;
  if (crc16(b.first(4)) != le16(b.data() + 4)) return ParseError::bad_header_crc;
  const std::size_t len = le16(b.data() + 2);
  if (b.size() < len + 8) return ParseError::truncated;
  if (b.size() > len + 8) return ParseError::trailing_bytes;
  const std::uint8_t* body = b.data() + kBxHeaderSize;
  if (crc16({body, len}) != le16(body + len)) return ParseError::bad_body_crc;
  std::size_t pos = 0;
  auto need = [&](std::size_t n) { return pos + n <= len; };
  if (!need(1)) return ParseError::truncated;
  const std::size_t count = body[pos++];
  if (count > kMaxHandles) return ParseError::bad_count;
  for (std::size_t i = 0; i < count; ++i) {
    HandleRecord r{};
    if (!need(2)) return ParseError::truncated;
    r.handle = body[pos];
    const std::uint8_t status = body[pos + 1];
    pos += 2;
    if (status == 0x01) {
      r.state = HandleState::valid;
    } else if (status == 0x02) {
      r.state = HandleState::missing;
    } else if (status == 0x04) {
      r.state = HandleState::disabled;
    } else {
      return ParseError::bad_handle_status;
    }
    if (r.state != HandleState::disabled) {
      if (option & 0x0001) {
        if (r.state == HandleState::valid) {
          if (!need(32)) return ParseError::truncated;
          float v[8];
          for (int k = 0; k < 8; ++k) {
            v[k] = lef32(body + pos + 4 * k);
            if (!std::isfinite(v[k])) return ParseError::non_finite;
          }
          r.q = {v[0], v[1], v[2], v[3]};
          r.t_mm = {v[4], v[5], v[6]};
          r.rms = v[7];
          if (!normalise(r.q)) return ParseError::bad_quaternion;
          r.has_transform = true;
          pos += 32;
        }
        if (!need(8)) return ParseError::truncated;
        r.port_status = le32(body + pos);
        r.frame = le32(body + pos + 4);
        r.has_port_status = true;
        pos += 8;
      }
      if (option & 0x0002) {
        if (!need(11)) return ParseError::truncated;
        pos += 11;
      }
      if (option & 0x0004) {
        if (!need(1)) return ParseError::truncated;
        pos += (body[pos] & 1) ? 13 : 1;
      }
    }
    out.handles[out.count++] = r;
  }
  if (option & 0x1000) {  // passive strays
    if (!need(1)) return ParseError::truncated;
    const std::size_t n = body[pos];
    pos += 1 + (n + 7) / 8 + 12 * n;
  }
  if (!need(2)) return ParseError::truncated;
  out.system_status = le16(body + pos);
  pos += 2;
  return pos == len ? ParseError::ok : ParseError::trailing_bytes;
}

std::span<std::uint8_t> ReplyFramer::free_space() {
  if (consumed_ > 0) {
    std::memmove(buf_.data(), buf_.data() + consumed_, size_ - consumed_);
    size_ -= consumed_;
    consumed_ = 0;
  }
  if (size_ == buf_.size()) {  // a full buffer without one reply in it is garbage
    ++resyncs_;
    size_ = 0;
  }
  return {buf_.data() + size_, buf_.size() - size_};
}

ReplyFramer::Frame ReplyFramer::next() {
  for (;;) {
    const std::uint8_t* p = buf_.data() + consumed_;
    const std::size_t n = size_ - consumed_;
    if (n == 0) return {};
    if (p[0] == '\n' || p[0] == 0) {  // stray LF or NUL between replies: line noise
      ++consumed_;
      continue;
    }
    if (p[0] == 0xC4 && (n < 2 || p[1] == 0xA5)) {
      if (n < kBxHeaderSize) return {};
      const std::size_t total = bx_total_size({p, n});
      if (total == 0) {  // header CRC wrong: resynchronise byte by byte
        ++header_crc_errors_;
        ++resyncs_;
        ++consumed_;
        continue;
      }
      if (n < total) return {};
      consumed_ += total;
      return {Kind::binary, {p, total}};
    }
    const auto* cr = static_cast<const std::uint8_t*>(std::memchr(p, '\r', n));
    if (!cr) return {};
    const auto len = static_cast<std::size_t>(cr - p);
    consumed_ += len + 1;
    return {Kind::ascii, {p, len}};
  }
}

std::string encode_tx_payload(const TrackingReply& reply) {
  std::string s = hex2(static_cast<unsigned>(reply.count));
  for (std::size_t i = 0; i < reply.count; ++i) {
    const HandleRecord& r = reply.handles[i];
    s += hex2(r.handle);
    switch (r.state) {
      case HandleState::valid:
        for (double q : r.q) append_signed(s, q, 5, 1e-4);
        for (double t : r.t_mm) append_signed(s, t, 6, 0.01);
        append_signed(s, r.rms, 5, 1e-4);
        break;
      case HandleState::missing: s += "MISSING"; break;
      case HandleState::disabled: s += "DISABLED"; break;
      case HandleState::unoccupied: s += "UNOCCUPIED"; break;
    }
    s += hex4(r.port_status >> 16) + hex4(r.port_status & 0xFFFF);
    s += hex4(r.frame >> 16) + hex4(r.frame & 0xFFFF);
    s += '\n';
  }
  s += hex4(reply.system_status);
  return s;
}

std::vector<std::uint8_t> encode_bx(const TrackingReply& reply) {
  std::vector<std::uint8_t> body;
  body.push_back(static_cast<std::uint8_t>(reply.count));
  for (std::size_t i = 0; i < reply.count; ++i) {
    const HandleRecord& r = reply.handles[i];
    body.push_back(r.handle);
    body.push_back(r.state == HandleState::valid ? 0x01 : r.state == HandleState::disabled ? 0x04 : 0x02);
    if (r.state == HandleState::valid) {
      for (double q : r.q) putf(body, q);
      for (double t : r.t_mm) putf(body, t);
      putf(body, r.rms);
    }
    if (r.state != HandleState::disabled) {
      put32(body, r.port_status);
      put32(body, r.frame);
    }
  }
  put16(body, reply.system_status);
  std::vector<std::uint8_t> out{0xC4, 0xA5};
  put16(out, static_cast<unsigned>(body.size()));
  put16(out, crc16(out));
  out.insert(out.end(), body.begin(), body.end());
  put16(out, crc16(body));
  return out;
}

bool parse_phsr(std::string_view p, std::vector<PhsrEntry>& out) {
  out.clear();
  std::uint32_t n = 0;
  if (p.size() < 2 || !parse_hex(p.substr(0, 2), n) || p.size() != 2 + 5 * std::size_t{n}) return false;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t h = 0, st = 0;
    if (!parse_hex(p.substr(2 + 5 * i, 2), h) || !parse_hex(p.substr(4 + 5 * i, 3), st)) return false;
    out.push_back({static_cast<std::uint8_t>(h), static_cast<std::uint16_t>(st)});
  }
  return true;
}

}  // namespace lapnav::emtracker::ndi
