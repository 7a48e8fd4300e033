// MCAP reader: walks the data section record by record. Every record is parsed strictly (its
// fields fill its length exactly); a chunk must decompress to its stated size with its CRC; a
// record that fails is damage, and the walk goes on at the next offset where a chunk or an
// attachment verifies by its CRC, or where the data end is followed by a summary that verifies.
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>

#include <cerrno>
#include <cstring>
#include <map>
#include <optional>

#include "lapnav/io/mcap.hpp"
#include "mcap_records.hpp"

namespace lapnav::io {

using namespace mcap;

namespace {

using Bytes = std::span<const std::uint8_t>;
using Why = std::optional<std::string>;  // empty: the record is good

// Larger than any chunk lapnav writes (a chunk holds at least one message: a frame).
constexpr std::uint64_t kMaxChunkBytes = std::uint64_t{256} << 20;

class MappedFile {
 public:
  ~MappedFile() {
    if (base_ && base_ != MAP_FAILED) ::munmap(base_, size_);
  }
  core::Status open(const std::string& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return core::invalid(path, std::string("cannot open: ") + std::strerror(errno));
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd);
      return core::invalid(path, "not a regular file");
    }
    size_ = static_cast<std::size_t>(st.st_size);
    if (size_ > 0) base_ = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
    ::close(fd);
    if (base_ == MAP_FAILED) return core::invalid(path, std::string("cannot map: ") + std::strerror(errno));
    return {};
  }
  Bytes bytes() const { return {static_cast<const std::uint8_t*>(base_), size_}; }

 private:
  void* base_ = nullptr;
  std::size_t size_ = 0;
};

std::string opcode_name(std::uint8_t op) {
  static const char* names[] = {
      "",         "header",         "footer",         "schema",     "channel",          "message",
      "chunk",    "message index",  "chunk index",    "attachment", "attachment index", "statistics",
      "metadata", "metadata index", "summary offset", "data end"};
  if (op >= 1 && op <= 0x0F) return names[op];
  char buf[32];
  std::snprintf(buf, sizeof buf, "unknown opcode 0x%02x", op);
  return buf;
}

bool parse_map(FieldReader r, std::map<std::string, std::string>* out) {
  while (r.ok() && !r.at_end()) {
    std::string k = r.str(), v = r.str();
    if (out && r.ok()) out->emplace(std::move(k), std::move(v));
  }
  return r.ok();
}

class Walker {
 public:
  Walker(Bytes file, McapVisitor& visitor, McapReadReport& report) : f_(file), visitor_(visitor), report_(report) {}

  void run() {
    std::uint64_t pos = sizeof kMagic;
    bool first = true;
    while (pos < f_.size()) {
      if (visitor_.finished()) return;
      std::uint64_t end = 0;
      Why why = record(pos, first, true, end);
      first = false;
      if (!why) {
        pos = end;
        if (ended_) return;
        continue;
      }
      const std::uint64_t next = resync(pos + 1);
      damage(pos, next - pos, "at byte " + std::to_string(pos) + ": " + *why);
      pos = next;
      if (ended_) return;
    }
    const bool cut_noted =
        !report_.damage.empty() && report_.damage.back().offset + report_.damage.back().length == f_.size();
    if (!ended_ && !cut_noted)
      damage(pos, 0, "the file ends before the data end record (the recording was not closed)");
  }

 private:
  void damage(std::uint64_t at, std::uint64_t length, std::string what) {
    report_.damage.push_back({at, length, std::move(what)});
    report_.damaged_bytes += length;
  }

  // The record at `pos`: its opcode and content, or why not.
  Why frame(std::uint64_t pos, std::uint8_t& op, Bytes& content, std::uint64_t& end) const {
    if (f_.size() - pos < kRecordPrefix) return "a record's opcode and length are cut off at the end of the file";
    FieldReader r(f_.subspan(pos, kRecordPrefix));
    op = r.u8();
    const std::uint64_t length = r.u64();
    if (length > f_.size() - pos - kRecordPrefix)
      return "a " + opcode_name(op) + " record of " + std::to_string(length) +
             " bytes runs past the end of the file (the recording was cut short)";
    content = f_.subspan(pos + kRecordPrefix, length);
    end = pos + kRecordPrefix + length;
    return {};
  }

  // Parses (and when `deliver`, hands over) the record at `pos`.
  Why record(std::uint64_t pos, bool first, bool deliver, std::uint64_t& end) {
    std::uint8_t op = 0;
    Bytes content;
    if (Why w = frame(pos, op, content, end)) return w;
    if (first != (op == kHeader)) return first ? "the file does not start with a header record" : "a second header";
    FieldReader r(content);
    switch (op) {
      case kHeader: {
        std::string profile = r.str(), library = r.str();
        if (!r.at_end()) return "a malformed header record";
        if (deliver) report_.profile = std::move(profile), report_.library = std::move(library);
        return {};
      }
      case kSchema:
      case kChannel:
      case kMessage: {
        Pending p;
        if (Why w = inner(op, content, p)) return w;
        if (deliver) hand_over(p);
        return {};
      }
      case kChunk: return chunk(content, deliver);
      case kMessageIndex: {
        r.u16();
        FieldReader entries = r.region();
        if (!r.at_end() || entries.remaining() % 16 != 0) return "a malformed message index record";
        return {};
      }
      case kAttachment: return attachment(content, deliver);
      case kMetadata: {
        r.str();
        if (!parse_map(r.region(), nullptr) || !r.at_end()) return "a malformed metadata record";
        return {};
      }
      case kDataEnd: {
        const std::uint32_t crc = r.u32();
        if (!r.at_end()) return "a malformed data end record";
        if (deliver) data_end(pos, crc, end);
        return {};
      }
      default: return "a " + opcode_name(op) + " record where the data section has none";
    }
  }

  // Schemas, channels and messages parsed but not yet handed over: a chunk hands over nothing
  // until all of it has parsed.
  struct Pending {
    std::vector<McapSchema> schemas;
    std::vector<McapChannel> channels;
    std::vector<McapMessage> messages;
    std::map<std::uint16_t, McapChannel> new_channels;
  };

  Why inner(std::uint8_t op, Bytes content, Pending& p) const {
    FieldReader r(content);
    if (op == kSchema) {
      McapSchema s;
      s.id = r.u16();
      s.name = r.str();
      s.encoding = r.str();
      auto data = r.bytes(r.u32());
      if (!r.at_end() || s.id == 0) return "a malformed schema record";
      s.data.assign(data.begin(), data.end());
      p.schemas.push_back(std::move(s));
    } else if (op == kChannel) {
      McapChannel c;
      c.id = r.u16();
      c.schema_id = r.u16();
      c.topic = r.str();
      c.message_encoding = r.str();
      if (!parse_map(r.region(), &c.metadata) || !r.at_end()) return "a malformed channel record";
      p.new_channels[c.id] = c;
      p.channels.push_back(std::move(c));
    } else if (op == kMessage) {
      McapMessage m;
      m.channel_id = r.u16();
      m.sequence = r.u32();
      m.log_time = r.u64();
      m.publish_time = r.u64();
      m.data = r.bytes(r.remaining());
      if (!r.ok()) return "a malformed message record";
      if (!channels_.count(m.channel_id) && !p.new_channels.count(m.channel_id))
        return "a message on channel " + std::to_string(m.channel_id) + ", which no channel record defines";
      p.messages.push_back(m);
    } else {
      return "a " + opcode_name(op) + " record inside a chunk";
    }
    return {};
  }

  void hand_over(const Pending& p) {
    for (const auto& s : p.schemas)
      if (schemas_.emplace(s.id, s).second) visitor_.schema(s);
    for (const auto& c : p.channels)
      if (channels_.emplace(c.id, c).second) visitor_.channel(c);
    for (const auto& m : p.messages) {
      visitor_.message(channels_.at(m.channel_id), m);
      ++report_.messages;
    }
  }

  Why chunk(Bytes content, bool deliver) {
    FieldReader r(content);
    r.u64();
    r.u64();
    const std::uint64_t size = r.u64();
    const std::uint32_t crc = r.u32();
    const std::string compression = r.str();
    const Bytes records = r.bytes(r.u64());
    if (!r.at_end()) return "a malformed chunk record";
    Bytes plain = records;
    if (compression == "zstd") {
      if (size > kMaxChunkBytes)
        return "a chunk that claims " + std::to_string(size) + " bytes, more than this reader takes";
      if (ZSTD_getFrameContentSize(records.data(), records.size()) != size)
        return "a chunk whose zstd data does not declare its size";
      buffer_.resize(static_cast<std::size_t>(size));
      const std::size_t n = ZSTD_decompress(buffer_.data(), buffer_.size(), records.data(), records.size());
      if (ZSTD_isError(n) || n != size) return "a chunk whose zstd data does not decompress to its size";
      plain = buffer_;
    } else if (!compression.empty()) {
      return "a chunk compressed with '" + compression + "', which this reader does not read";
    } else if (size != records.size()) {
      return "an uncompressed chunk whose size differs from its records' length";
    }
    if (crc != 0 && crc32_of(plain) != crc) return "a chunk whose CRC does not match its records (a flipped bit)";
    if (crc == 0 && !deliver) return "a chunk without a CRC";  // resynchronisation needs one
    Pending p;
    for (std::uint64_t at = 0; at < plain.size();) {
      if (plain.size() - at < kRecordPrefix) return "a chunk whose last record is cut off";
      FieldReader h(plain.subspan(at, kRecordPrefix));
      const std::uint8_t op = h.u8();
      const std::uint64_t length = h.u64();
      if (length > plain.size() - at - kRecordPrefix) return "a chunk whose last record runs past its end";
      if (Why w = inner(op, plain.subspan(at + kRecordPrefix, length), p)) return "in a chunk, " + *w;
      at += kRecordPrefix + length;
    }
    if (deliver) {
      hand_over(p);
      ++report_.chunks;
    }
    return {};
  }

  Why attachment(Bytes content, bool deliver) {
    FieldReader r(content);
    McapAttachment a;
    a.log_time = r.u64();
    a.create_time = r.u64();
    a.name = r.str();
    a.media_type = r.str();
    a.data = r.bytes(r.u64());
    const std::size_t covered = content.size() - r.remaining();
    const std::uint32_t crc = r.u32();
    if (!r.at_end()) return "a malformed attachment record";
    if (crc == 0 && !deliver) return "an attachment without a CRC";
    if (crc != 0 && crc32_of(content.first(covered)) != crc)
      return "an attachment whose CRC does not match its data (a flipped bit)";
    if (deliver) {
      visitor_.attachment(a);
      ++report_.attachments;
    }
    return {};
  }

  // The data end at `pos`: checks the data section's CRC and the summary after it.
  void data_end(std::uint64_t pos, std::uint32_t crc, std::uint64_t end) {
    ended_ = true;
    const bool crc_ok = crc == 0 || crc32_of(f_.first(pos)) == crc;
    if (!crc_ok && report_.damage.empty())
      damage(pos, end - pos, "the data section's CRC does not match: a record outside the chunks is damaged");
    report_.data_end = crc_ok && report_.damage.empty();
    if (Why w = summary(end)) {
      damage(end, f_.size() - end, "after the data end: " + *w);
    } else {
      report_.summary = true;
    }
  }

  Why summary(std::uint64_t start) const {
    for (std::uint64_t pos = start;;) {
      std::uint8_t op = 0;
      Bytes content;
      std::uint64_t end = 0;
      if (f_.size() == start) return "no summary and no footer (the recording was not closed)";
      if (Why w = frame(pos, op, content, end)) return w;
      if (op != kFooter) {
        if (op < kSchema || op == kMessage || op == kChunk || op == kMessageIndex || op == kAttachment ||
            op == kMetadata || op > kSummaryOffset)
          return "a " + opcode_name(op) + " record in the summary";
        pos = end;
        continue;
      }
      FieldReader r(content);
      const std::uint64_t summary_start = r.u64();
      r.u64();
      const std::uint32_t crc = r.u32();
      if (!r.at_end()) return "a malformed footer";
      if (f_.size() - end != sizeof kMagic || std::memcmp(f_.data() + end, kMagic, sizeof kMagic) != 0)
        return "the footer is not followed by the closing magic and the end of the file";
      if (summary_start != start) return "the footer points at the wrong summary";
      // The CRC covers the summary and the footer up to the CRC itself.
      if (crc != 0 && crc32_of(f_.subspan(start, pos + kRecordPrefix + 16 - start)) != crc)
        return "the summary's CRC does not match (a flipped bit)";
      return {};
    }
  }

  // The first offset from `from` where a record verifies by a CRC, or the end of the file.
  std::uint64_t resync(std::uint64_t from) {
    for (std::uint64_t q = from; q + kRecordPrefix <= f_.size(); ++q) {
      const std::uint8_t op = f_[q];
      if (op != kChunk && op != kAttachment && op != kDataEnd) continue;
      std::uint64_t end = 0;
      if (op == kDataEnd) {
        std::uint8_t o = 0;
        Bytes content;
        if (frame(q, o, content, end) || content.size() != 4 || summary(end)) continue;
        return q;
      }
      if (!record(q, false, false, end)) return q;
    }
    return f_.size();
  }

  Bytes f_;
  McapVisitor& visitor_;
  McapReadReport& report_;
  std::map<std::uint16_t, McapSchema> schemas_;
  std::map<std::uint16_t, McapChannel> channels_;
  std::vector<std::uint8_t> buffer_;
  bool ended_ = false;
};

}  // namespace

core::Result<McapReadReport> read_mcap(const std::string& path, McapVisitor& visitor) {
  MappedFile file;
  if (auto st = file.open(path); !st) return st.error();
  const Bytes bytes = file.bytes();
  if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    return core::invalid(path, "not an MCAP file (it does not start with the MCAP magic)");
  McapReadReport report;
  report.file_bytes = bytes.size();
  Walker(bytes, visitor, report).run();
  return report;
}

}  // namespace lapnav::io
