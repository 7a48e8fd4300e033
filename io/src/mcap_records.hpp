#pragma once
// The MCAP specification's record layout: little-endian integers, strings and byte arrays behind
// a uint32 length, maps behind a uint32 byte length, each record an opcode and a uint64 length.
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace lapnav::io::mcap {

inline constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

inline constexpr std::size_t kRecordPrefix = 9;               // opcode, uint64 length
inline constexpr std::size_t kMessagePrefix = 2 + 4 + 8 + 8;  // channel, sequence, two times

inline std::uint32_t crc32_of(std::span<const std::uint8_t> bytes, std::uint32_t crc = 0) {
  // zlib's crc32 takes a uInt length: long spans in pieces.
  while (!bytes.empty()) {
    const std::size_t n = std::min<std::size_t>(bytes.size(), 1u << 30);
    crc = static_cast<std::uint32_t>(::crc32(crc, bytes.data(), static_cast<uInt>(n)));
    bytes = bytes.subspan(n);
  }
  return crc;
}

// Appends fields to a byte buffer.
class RecordBuilder {
 public:
  explicit RecordBuilder(std::vector<std::uint8_t>& out) : out_(out) {}
  void u8(std::uint8_t v) { out_.push_back(v); }
  void u16(std::uint16_t v) { le(v, 2); }
  void u32(std::uint32_t v) { le(v, 4); }
  void u64(std::uint64_t v) { le(v, 8); }
  void bytes(std::span<const std::uint8_t> b) { out_.insert(out_.end(), b.begin(), b.end()); }
  void str(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size()));
    out_.insert(out_.end(), s.begin(), s.end());
  }
  // Starts a record; finish it with end_record(start).
  std::size_t begin_record(std::uint8_t opcode) {
    const std::size_t start = out_.size();
    u8(opcode);
    u64(0);
    return start;
  }
  void end_record(std::size_t start) { patch_u64(start + 1, out_.size() - start - kRecordPrefix); }
  // A uint32 byte-length prefix (maps, arrays); finish with end_u32_length(start).
  std::size_t begin_u32_length() {
    const std::size_t start = out_.size();
    u32(0);
    return start;
  }
  void end_u32_length(std::size_t start) {
    const auto n = static_cast<std::uint32_t>(out_.size() - start - 4);
    std::memcpy(out_.data() + start, &n, 4);
  }
  void patch_u64(std::size_t at, std::uint64_t v) {
    for (int i = 0; i < 8; ++i) out_[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
  }

 private:
  void le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  std::vector<std::uint8_t>& out_;
};

// Reads fields from a bounded span; every read fails (and stays failed) past its end.
class FieldReader {
 public:
  explicit FieldReader(std::span<const std::uint8_t> b) : b_(b) {}
  bool ok() const { return ok_; }
  bool at_end() const { return ok_ && pos_ == b_.size(); }
  std::size_t remaining() const { return ok_ ? b_.size() - pos_ : 0; }
  std::uint8_t u8() { return static_cast<std::uint8_t>(le(1)); }
  std::uint16_t u16() { return static_cast<std::uint16_t>(le(2)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(le(4)); }
  std::uint64_t u64() { return le(8); }
  std::span<const std::uint8_t> bytes(std::uint64_t n) {
    if (!ok_ || n > b_.size() - pos_) {
      ok_ = false;
      return {};
    }
    auto s = b_.subspan(pos_, static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return s;
  }
  std::string str() {
    auto s = bytes(u32());
    return {s.begin(), s.end()};
  }
  // A uint32 byte-length prefixed region (a map or an array), as its own reader.
  FieldReader region() { return FieldReader(bytes(u32()), ok_); }

 private:
  FieldReader(std::span<const std::uint8_t> b, bool ok) : b_(b), ok_(ok) {}
  std::uint64_t le(int n) {
    auto s = bytes(static_cast<std::uint64_t>(n));
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < s.size(); ++i) v |= static_cast<std::uint64_t>(s[i]) << (8 * i);
    return v;
  }
  std::span<const std::uint8_t> b_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

}  // namespace lapnav::io::mcap
