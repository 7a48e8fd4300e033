#pragma once
// Ascension Flock of Birds / MiniBird RS-232 record codec. Pure functions.
// Section numbers refer to docs/protocols.md.
//
// Words (docs/protocols.md §2.3): a 16-bit two's-complement word W travels as two bytes, LS byte first:
//   LS = phasing bit (1 only on a record's first byte) | W bits 8..2
//   MS = 0 | W bits 15..9
// so W = ((MS & 0x7F) << 9) | ((LS & 0x7F) << 2): 14 significant bits.
// Record = the format's words, then a raw button byte (BUTTON MODE on), then a raw FBB
// address byte (GROUP MODE on).
// Scaling (docs/protocols.md §2.4): position W/32768 x full scale (36 in = 914.4 mm, 72 in when parameter 3
// is 1); angles W/32768 x 180 deg; matrix elements and quaternion components W/32768.
//
// Orientation convention (the sources leave it open, docs/protocols.md §4.3 item 24; we fix it here and test
// it): the pose is T_field_sensor with rotation R = Rz(azimuth) Ry(elevation) Rx(roll),
// angles as the ANGLES words Zang, Yang, Xang. The MATRIX words are the bird's matrix
// M = R^T sent column by column (so R row by row), and the QUATERNION words (q0 scalar
// first) are the rotation M, i.e. the conjugate of R's quaternion.
#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

namespace lapnav::emtracker::bird {

enum class RecordFormat : std::uint8_t {
  position = 'V',
  angles = 'W',
  matrix = 'X',
  position_angles = 'Y',
  position_matrix = 'Z',
  quaternion = '\\',
  position_quaternion = ']',
};
std::optional<RecordFormat> format_from_byte(std::uint8_t command);
std::optional<RecordFormat> format_from_name(std::string_view name);
std::string_view to_string(RecordFormat f);
std::size_t words_in(RecordFormat f);
bool has_position(RecordFormat f);
bool has_orientation(RecordFormat f);

inline constexpr double kMmPerInch = 25.4;
inline constexpr double full_scale_mm(bool extended_72in) { return (extended_72in ? 72.0 : 36.0) * kMmPerInch; }

struct RecordLayout {
  RecordFormat format = RecordFormat::position_quaternion;
  bool button = false;  // BUTTON MODE: one raw byte after the words
  bool group = false;   // GROUP MODE: one raw address byte at the end
  std::size_t bytes() const { return 2 * words_in(format) + (button ? 1 : 0) + (group ? 1 : 0); }
};
inline constexpr std::size_t kMaxRecordBytes = 2 * 12 + 2;

std::int16_t decode_word(std::uint8_t ls, std::uint8_t ms);
void encode_word(std::int16_t w, bool first, std::uint8_t* out);

struct BirdRecord {
  bool has_position = false;
  bool has_orientation = false;
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // R, unit, w >= 0
  std::uint8_t button = 0;
  std::uint8_t address = 0;  // FBB address in group mode, else 0
};

enum class RecordError { ok, wrong_size, bad_phasing, bad_address, bad_rotation };
std::string_view to_string(RecordError e);

// Decodes one complete record. Rejects a rotation that is not one (matrix not orthonormal,
// quaternion not unit) within the wire's 14-bit resolution.
RecordError decode_record(std::span<const std::uint8_t> bytes, const RecordLayout& layout, double full_scale_mm,
                          BirdRecord& out);
// Encodes as the bird does (values rounded to the 14 bits that travel, clamped to range).
std::array<std::uint8_t, kMaxRecordBytes> encode_record(const BirdRecord& rec, const RecordLayout& layout,
                                                        double full_scale_mm);

// Angles are R = Rz(azimuth) Ry(elevation) Rx(roll): core::quaternion_from_euler_zyx.

// Byte-fed record framing on the phasing bit, with resynchronisation (docs/protocols.md §4.3 item 19).
class RecordFramer {
 public:
  explicit RecordFramer(RecordLayout layout = {}, std::uint8_t max_address = 0)
      : layout_(layout), max_address_(max_address) {}
  void set_layout(RecordLayout layout, std::uint8_t max_address);
  void reset() {
    size_ = 0;
    skipping_ = false;
  }
  // Feeds bytes; each complete, well-phased record is passed to on_record(span), which must
  // not keep the span. Partial records carry over to the next push.
  template <class F>
  void push(std::span<const std::uint8_t> bytes, F&& on_record) {
    for (std::uint8_t b : bytes) {
      if (size_ == 0) {
        if (!(b & 0x80)) {
          if (!skipping_) ++resyncs_;  // not a record start: skip until the next phasing byte
          skipping_ = true;
          ++discarded_bytes_;
          continue;
        }
        skipping_ = false;
      } else if ((b & 0x80) && size_ < words_bytes()) {
        ++phasing_errors_;  // a new record starts inside this one: bytes were lost
        ++resyncs_;
        discarded_bytes_ += size_;
        size_ = 0;
      }
      buf_[size_++] = b;
      if (size_ == layout_.bytes()) {
        size_ = 0;
        if (layout_.group && (buf_[layout_.bytes() - 1] == 0 || buf_[layout_.bytes() - 1] > max_address_)) {
          ++bad_addresses_;
          continue;
        }
        on_record(std::span<const std::uint8_t>(buf_.data(), layout_.bytes()));
      }
    }
  }
  std::uint64_t phasing_errors() const { return phasing_errors_; }
  std::uint64_t discarded_bytes() const { return discarded_bytes_; }
  std::uint64_t bad_addresses() const { return bad_addresses_; }
  // Times the framer lost the record boundary and had to look for the next phasing byte.
  std::uint64_t resyncs() const { return resyncs_; }

 private:
  std::size_t words_bytes() const { return 2 * words_in(layout_.format); }
  RecordLayout layout_;
  std::uint8_t max_address_;
  std::array<std::uint8_t, kMaxRecordBytes> buf_{};
  std::size_t size_ = 0;
  std::uint64_t phasing_errors_ = 0;
  std::uint64_t discarded_bytes_ = 0;
  std::uint64_t bad_addresses_ = 0;
  std::uint64_t resyncs_ = 0;
  bool skipping_ = false;
};

}  // namespace lapnav::emtracker::bird
