#pragma once
// NDI Combined API wire codec (Aurora; Polaris shares it). Pure functions, bytes in and out.
// Section numbers refer to docs/protocols.md.
//
// Commands (docs/protocols.md §1.2): "NAME:" + parameters + CRC16 as 4 upper-case hex digits + CR; the CRC
// covers NAME through the last parameter character, colon included.
// ASCII replies (docs/protocols.md §1.3): payload + CRC16 (4 hex) + CR; the CRC covers the payload, LFs too.
// CRC (docs/protocols.md §1.4): CRC-16/ARC: poly 0x8005 reflected (0xA001), init 0, no final XOR.
// TX reply, option 0x0001 (docs/protocols.md §1.10):
//   NN (2 hex handle count), then per handle: HH (2 hex) and either
//     Q0 Qx Qy Qz (sign + 5 digits, x1e-4) Tx Ty Tz (sign + 6 digits, x0.01 mm)
//     RMS (sign + 5 digits, x1e-4) PORTSTATUS (8 hex) FRAME (8 hex)
//   or MISSING / DISABLED / UNOCCUPIED followed (usually) by PORTSTATUS FRAME; then LF.
//   After the handles: SYSTEMSTATUS (4 hex).
// BX reply, option 0x0001 (docs/protocols.md §1.11): header C4 A5 | length u16 | header CRC u16 (over bytes
//   0-3), body of `length` bytes, body CRC u16; all little-endian. Body: count u8, per
//   handle: handle u8, status u8 (1 valid, 2 missing, 4 disabled); valid: 8 x float32
//   (q0 qx qy qz tx ty tz rms); not disabled: port status u32, frame u32. Then system
//   status u16.
// Other reply-option blocks are parsed for layout and skipped (the captures in
// ../shared/data use them): 0x0002 tool + marker info (TX 22 hex, BX 11 bytes), 0x0004
// single stray (TX 2 hex status [+ 3 x 7 chars], BX status u8 [+ 3 floats], coordinates
// when status bit 0 is set), and 0x1000 passive strays after the handles (TX: 2 hex count,
// ceil(n/4) hex out-of-volume digits, n x 3 x 7 chars; BX: u8 count, ceil(n/8) bytes,
// n x 3 floats). 0x0008 (marker positions) is refused: nothing here sends it.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace lapnav::emtracker::ndi {

std::uint16_t crc16(std::span<const std::uint8_t> bytes, std::uint16_t crc = 0);
std::uint16_t crc16(std::string_view text, std::uint16_t crc = 0);

// Colon-form command with CRC and CR, e.g. make_command("PHSR", "01") == "PHSR:01E03E\r".
std::string make_command(std::string_view name, std::string_view params = {});

// A reply line as received, without its CR: payload and verified CRC, or why not.
enum class LineCheck { ok, too_short, bad_crc_digits, bad_crc };
struct CheckedLine {
  LineCheck check = LineCheck::too_short;
  std::string_view payload;
};
CheckedLine check_reply_line(std::string_view line);
// Appends CRC and CR to a payload: what a device sends.
std::string make_reply(std::string_view payload);

enum class ReplyClass { okay, error, warning, reset, data };
struct ReplyKind {
  ReplyClass cls = ReplyClass::data;
  int code = -1;  // ERRORxx / WARNINGxx code where present
};
ReplyKind classify(std::string_view payload);
// What ERRORxx means (docs/protocols.md §1.12), for messages.
std::string_view error_meaning(int code);

// Port-status bits (docs/protocols.md §1.10).
inline constexpr std::uint32_t kPortOccupied = 0x01;
inline constexpr std::uint32_t kPortInitialized = 0x10;
inline constexpr std::uint32_t kPortEnabled = 0x20;
inline constexpr std::uint32_t kPortOutOfVolume = 0x40;
inline constexpr std::uint32_t kPortPartiallyOut = 0x80;
// System-status bits that mean the set of tools changed (hot-plug, docs/protocols.md §1.10, §4.1 item 8).
inline constexpr std::uint16_t kSystemPortOccupied = 0x0040;
inline constexpr std::uint16_t kSystemPortUnoccupied = 0x0080;

enum class HandleState : std::uint8_t { valid, missing, disabled, unoccupied };

struct HandleRecord {
  std::uint8_t handle = 0;
  HandleState state = HandleState::missing;
  bool has_transform = false;
  std::array<double, 4> q{1, 0, 0, 0};  // w x y z, unit
  std::array<double, 3> t_mm{0, 0, 0};
  double rms = 0;
  bool has_port_status = false;
  std::uint32_t port_status = 0;
  std::uint32_t frame = 0;
};

inline constexpr std::size_t kMaxHandles = 16;

struct TrackingReply {
  std::size_t count = 0;
  std::array<HandleRecord, kMaxHandles> handles{};
  std::uint16_t system_status = 0;
};

enum class ParseError {
  ok,
  bad_count,       // handle count missing, not hex, or above kMaxHandles
  truncated,       // ended inside a record
  bad_field,       // a field that is not what the format says (sign, digit, hex)
  bad_quaternion,  // rotation not unit within the wire's rounding: never a pose
  missing_lf,      // a TX handle record not closed by LF
  trailing_bytes,  // bytes after the system status
  bad_start,       // BX without C4 A5
  bad_header_crc,
  bad_body_crc,
  bad_handle_status,   // BX status byte other than 1, 2, 4
  non_finite,          // BX float that is NaN or infinite
  unsupported_option,  // reply option with bits this parser does not know
};
std::string_view to_string(ParseError e);

inline constexpr std::uint16_t kDefaultReplyOption = 0x0001;
ParseError parse_tx(std::string_view payload, TrackingReply& out, std::uint16_t option = kDefaultReplyOption);
ParseError parse_bx(std::span<const std::uint8_t> reply, TrackingReply& out,
                    std::uint16_t option = kDefaultReplyOption);

// Bytes a BX reply takes on the wire given its 6-byte header (0 if the header is invalid).
inline constexpr std::size_t kBxHeaderSize = 6;
std::size_t bx_total_size(std::span<const std::uint8_t> header);

// Byte-fed reply framing for a request/response link: ASCII replies end at CR, BX replies
// are known by their start sequence and header length. Garbage is skipped and counted.
class ReplyFramer {
 public:
  enum class Kind { none, ascii, binary };
  struct Frame {
    Kind kind = Kind::none;
    std::span<const std::uint8_t> bytes;  // ASCII without its CR; valid until the next call
  };
  std::span<std::uint8_t> free_space();
  void commit(std::size_t n) { size_ += n; }
  Frame next();
  void clear() { size_ = consumed_ = 0; }
  std::size_t pending() const { return size_ - consumed_; }
  std::uint64_t header_crc_errors() const { return header_crc_errors_; }
  std::uint64_t resyncs() const { return resyncs_; }

 private:
  std::array<std::uint8_t, 8192> buf_{};
  std::size_t size_ = 0;
  std::size_t consumed_ = 0;
  std::uint64_t header_crc_errors_ = 0;
  std::uint64_t resyncs_ = 0;
};

// Encoders, as the device produces them (for the emulator, tests and benchmarks).
std::string encode_tx_payload(const TrackingReply& reply);
std::vector<std::uint8_t> encode_bx(const TrackingReply& reply);

// PHSR reply (docs/protocols.md §1.8): NN then NN x (handle 2 hex, status 3 hex).
struct PhsrEntry {
  std::uint8_t handle;
  std::uint16_t status;
};
bool parse_phsr(std::string_view payload, std::vector<PhsrEntry>& out);

// Hex helpers shared by the NDI code.
bool parse_hex(std::string_view text, std::uint32_t& value);
std::string hex2(unsigned value);

}  // namespace lapnav::emtracker::ndi
