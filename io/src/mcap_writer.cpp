// MCAP writer: the data section as chunks with their message indexes, then the data end, the
// summary (schemas, channels, statistics, chunk and attachment indexes, their offsets) and the
// footer, as the MCAP specification lays them out.
#include <fcntl.h>
#include <limits.h>
#include <sys/uio.h>
#include <unistd.h>
#include <zstd.h>

#include <cerrno>
#include <cstring>
#include <map>
#include <optional>
#include <set>
#include <tuple>

#include "lapnav/io/mcap.hpp"
#include "mcap_records.hpp"

namespace lapnav::io {

using namespace mcap;

namespace {

struct ChunkIndex {
  std::uint64_t start_time, end_time, offset, length, index_length, compressed, uncompressed;
  std::map<std::uint16_t, std::uint64_t> index_offsets;
  std::string compression;
};

struct AttachmentIndex {
  std::uint64_t offset, length, log_time, create_time, data_size;
  std::string name, media_type;
};

void schema_record(RecordBuilder& b, const McapSchema& s) {
  const auto r = b.begin_record(kSchema);
  b.u16(s.id);
  b.str(s.name);
  b.str(s.encoding);
  b.u32(static_cast<std::uint32_t>(s.data.size()));
  b.bytes(s.data);
  b.end_record(r);
}

void channel_record(RecordBuilder& b, const McapChannel& c) {
  const auto r = b.begin_record(kChannel);
  b.u16(c.id);
  b.u16(c.schema_id);
  b.str(c.topic);
  b.str(c.message_encoding);
  const auto m = b.begin_u32_length();
  for (const auto& [k, v] : c.metadata) {
    b.str(k);
    b.str(v);
  }
  b.end_u32_length(m);
  b.end_record(r);
}

}  // namespace

struct McapWriter::State {
  int fd = -1;
  std::string path;
  McapWriterOptions options;
  std::vector<McapSchema> schemas;
  std::vector<McapChannel> channels;
  // The open chunk: its records, times, and per channel the messages' (log time, offset).
  std::vector<std::uint8_t> chunk, compressed, out, index;
  std::uint64_t chunk_start = 0, chunk_end = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_messages;
  std::set<std::uint16_t> chunk_schemas;
  ZSTD_CCtx* zstd = nullptr;
  // The file: bytes written, the data section's running CRC, what the summary indexes.
  std::uint64_t offset = 0;
  std::uint32_t data_crc = 0;
  std::vector<ChunkIndex> chunk_indexes;
  std::vector<AttachmentIndex> attachment_indexes;
  std::map<std::uint16_t, std::uint64_t> channel_counts;
  std::uint64_t messages = 0, first_time = 0, last_time = 0;
  std::optional<core::Error> failed;
  bool closed = false;

  // A piece of a record, and its CRC-32 when already known (0 and false: compute it).
  struct Part {
    std::span<const std::uint8_t> bytes;
    std::uint32_t crc = 0;
    bool crc_known = false;
  };

  // Appends the parts to the file with writev; on a failed write, cuts the file back to its
  // last whole record.
  core::Status write(std::initializer_list<Part> parts, bool data_section = true) {
    if (failed) return *failed;
    std::vector<iovec> io;
    std::size_t total = 0;
    for (const auto& p : parts) {
      io.push_back({const_cast<std::uint8_t*>(p.bytes.data()), p.bytes.size()});
      total += p.bytes.size();
    }
    const std::uint64_t good = offset;
    for (std::size_t done = 0, i = 0; done < total;) {
      const ssize_t n = ::writev(fd, io.data() + i, static_cast<int>(std::min<std::size_t>(io.size() - i, IOV_MAX)));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        const int e = n < 0 ? errno : EIO;
        if (::ftruncate(fd, static_cast<off_t>(good)) == 0) ::lseek(fd, static_cast<off_t>(good), SEEK_SET);
        failed = core::Error{core::ErrorKind::port_io, "cannot write " + path + ": " + std::strerror(e)};
        return *failed;
      }
      done += static_cast<std::size_t>(n);
      for (auto left = static_cast<std::size_t>(n); left > 0;) {  // past what was written
        const std::size_t step = std::min(left, io[i].iov_len);
        io[i].iov_base = static_cast<std::uint8_t*>(io[i].iov_base) + step;
        io[i].iov_len -= step;
        left -= step;
        if (io[i].iov_len == 0) ++i;
      }
    }
    if (data_section)
      for (const auto& p : parts)
        data_crc =
            p.crc_known
                ? static_cast<std::uint32_t>(::crc32_combine(data_crc, p.crc, static_cast<z_off_t>(p.bytes.size())))
                : crc32_of(p.bytes, data_crc);
    offset += total;
    return {};
  }
};

McapWriter::McapWriter(std::unique_ptr<State> state) : s_(std::move(state)) {}

McapWriter::~McapWriter() {
  if (s_->zstd) ZSTD_freeCCtx(s_->zstd);
  if (s_->fd >= 0) ::close(s_->fd);
}

core::Result<std::unique_ptr<McapWriter>> McapWriter::create(const std::string& path, McapWriterOptions options) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) return core::invalid(path, std::string("cannot create: ") + std::strerror(errno));
  auto s = std::make_unique<State>();
  s->fd = fd;
  s->path = path;
  s->options = std::move(options);
  if (s->options.compression == McapCompression::zstd) s->zstd = ZSTD_createCCtx();
  std::unique_ptr<McapWriter> w(new McapWriter(std::move(s)));
  auto& out = w->s_->out;
  RecordBuilder b(out);
  b.bytes(kMagic);
  const auto r = b.begin_record(kHeader);
  b.str(w->s_->options.profile);
  b.str(w->s_->options.library);
  b.end_record(r);
  if (auto st = w->s_->write({{out}}); !st) return st.error();
  return w;
}

std::uint16_t McapWriter::add_schema(std::string name, std::string encoding, std::vector<std::uint8_t> data) {
  const auto id = static_cast<std::uint16_t>(s_->schemas.size() + 1);  // 0 means "no schema"
  s_->schemas.push_back({id, std::move(name), std::move(encoding), std::move(data)});
  return id;
}

std::uint16_t McapWriter::add_channel(std::uint16_t schema_id, std::string topic, std::string message_encoding,
                                      std::map<std::string, std::string> metadata) {
  const auto id = static_cast<std::uint16_t>(s_->channels.size() + 1);
  s_->channels.push_back({id, schema_id, std::move(topic), std::move(message_encoding), std::move(metadata)});
  return id;
}

void McapWriter::add_message(const McapMessage& m) {
  auto& s = *s_;
  const bool first_in_chunk = s.chunk.empty();
  RecordBuilder b(s.chunk);
  auto& index = s.chunk_messages[m.channel_id];
  if (index.empty()) {
    // Each chunk carries the definitions its messages need, so that it reads alone.
    const auto& c = s.channels.at(m.channel_id - 1u);
    if (c.schema_id != 0 && s.chunk_schemas.insert(c.schema_id).second)
      schema_record(b, s.schemas.at(c.schema_id - 1u));
    channel_record(b, c);
  }
  s.chunk_start = first_in_chunk ? m.log_time : std::min(s.chunk_start, m.log_time);
  s.chunk_end = first_in_chunk ? m.log_time : std::max(s.chunk_end, m.log_time);
  index.emplace_back(m.log_time, s.chunk.size());
  const auto r = b.begin_record(kMessage);
  b.u16(m.channel_id);
  b.u32(m.sequence);
  b.u64(m.log_time);
  b.u64(m.publish_time);
  b.bytes(m.data);
  b.end_record(r);
  if (s.messages == 0 || m.log_time < s.first_time) s.first_time = m.log_time;
  s.last_time = std::max(s.last_time, m.log_time);
  ++s.messages;
  ++s.channel_counts[m.channel_id];
}

core::Status McapWriter::flush_chunk() {
  auto& s = *s_;
  if (s.failed) return *s.failed;
  if (s.chunk_messages.empty()) return {};
  std::span<const std::uint8_t> records = s.chunk;
  std::string compression;
  if (s.zstd) {
    s.compressed.resize(ZSTD_compressBound(s.chunk.size()));
    const std::size_t n = ZSTD_compressCCtx(s.zstd, s.compressed.data(), s.compressed.size(), s.chunk.data(),
                                            s.chunk.size(), s.options.zstd_level);
    if (ZSTD_isError(n)) return core::invalid(s.path, std::string("zstd: ") + ZSTD_getErrorName(n));
    records = std::span<const std::uint8_t>(s.compressed.data(), n);
    compression = "zstd";
  }
  // The chunk's fields, its records (written from where they are), then its message indexes.
  const std::uint32_t plain_crc = crc32_of(s.chunk);
  s.out.clear();
  RecordBuilder b(s.out);
  b.u8(kChunk);
  b.u64(8 + 8 + 8 + 4 + 4 + compression.size() + 8 + records.size());
  b.u64(s.chunk_start);
  b.u64(s.chunk_end);
  b.u64(s.chunk.size());
  b.u32(plain_crc);
  b.str(compression);
  b.u64(records.size());
  const std::size_t chunk_length = s.out.size() + records.size();
  ChunkIndex ci{s.chunk_start, s.chunk_end, s.offset, chunk_length, 0, records.size(), s.chunk.size(), {}, compression};
  s.index.clear();
  RecordBuilder x(s.index);
  for (const auto& [channel, entries] : s.chunk_messages) {
    ci.index_offsets[channel] = s.offset + chunk_length + s.index.size();
    const auto m = x.begin_record(kMessageIndex);
    x.u16(channel);
    const auto a = x.begin_u32_length();
    for (const auto& [t, at] : entries) {
      x.u64(t);
      x.u64(at);
    }
    x.end_u32_length(a);
    x.end_record(m);
  }
  ci.index_length = s.index.size();
  const bool raw = !s.zstd;
  if (auto st = s.write({{s.out}, {records, plain_crc, raw}, {s.index}}); !st) return st;
  s.chunk_indexes.push_back(std::move(ci));
  s.chunk.clear();
  s.chunk_messages.clear();
  s.chunk_schemas.clear();
  s.chunk_start = s.chunk_end = 0;
  return {};
}

core::Status McapWriter::attach(const McapAttachment& a) {
  auto& s = *s_;
  if (auto st = flush_chunk(); !st) return st;
  s.out.clear();
  RecordBuilder b(s.out);
  const auto r = b.begin_record(kAttachment);
  b.u64(a.log_time);
  b.u64(a.create_time);
  b.str(a.name);
  b.str(a.media_type);
  b.u64(a.data.size());
  b.bytes(a.data);
  b.u32(crc32_of(std::span(s.out).subspan(r + kRecordPrefix)));
  b.end_record(r);
  const AttachmentIndex ai{s.offset, s.out.size(), a.log_time, a.create_time, a.data.size(), a.name, a.media_type};
  if (auto st = s.write({{s.out}}); !st) return st;
  s.attachment_indexes.push_back(ai);
  return {};
}

core::Status McapWriter::sync() {
  if (s_->failed) return *s_->failed;
  if (::fdatasync(s_->fd) != 0) {
    s_->failed = core::Error{core::ErrorKind::port_io, "cannot sync " + s_->path + ": " + std::strerror(errno)};
    return *s_->failed;
  }
  return {};
}

core::Status McapWriter::close() {
  auto& s = *s_;
  if (s.closed) return {};
  s.closed = true;
  if (auto st = flush_chunk(); !st) return st;
  s.out.clear();
  RecordBuilder b(s.out);
  const auto end = b.begin_record(kDataEnd);
  b.u32(s.data_crc);
  b.end_record(end);
  const std::uint64_t summary_start = s.offset + s.out.size();
  // Summary groups, each one opcode's records, and where each starts.
  std::vector<std::tuple<std::uint8_t, std::uint64_t, std::uint64_t>> groups;
  auto group = [&](std::uint8_t opcode, auto&& records) {
    const std::uint64_t start = s.offset + s.out.size();
    records();
    const std::uint64_t length = s.offset + s.out.size() - start;
    if (length > 0) groups.emplace_back(opcode, start, length);
  };
  group(kSchema, [&] {
    for (const auto& x : s.schemas) schema_record(b, x);
  });
  group(kChannel, [&] {
    for (const auto& x : s.channels) channel_record(b, x);
  });
  group(kStatistics, [&] {
    const auto r = b.begin_record(kStatistics);
    b.u64(s.messages);
    b.u16(static_cast<std::uint16_t>(s.schemas.size()));
    b.u32(static_cast<std::uint32_t>(s.channels.size()));
    b.u32(static_cast<std::uint32_t>(s.attachment_indexes.size()));
    b.u32(0);
    b.u32(static_cast<std::uint32_t>(s.chunk_indexes.size()));
    b.u64(s.first_time);
    b.u64(s.last_time);
    const auto m = b.begin_u32_length();
    for (const auto& [channel, n] : s.channel_counts) {
      b.u16(channel);
      b.u64(n);
    }
    b.end_u32_length(m);
    b.end_record(r);
  });
  group(kChunkIndex, [&] {
    for (const auto& c : s.chunk_indexes) {
      const auto r = b.begin_record(kChunkIndex);
      b.u64(c.start_time);
      b.u64(c.end_time);
      b.u64(c.offset);
      b.u64(c.length);
      const auto m = b.begin_u32_length();
      for (const auto& [channel, at] : c.index_offsets) {
        b.u16(channel);
        b.u64(at);
      }
      b.end_u32_length(m);
      b.u64(c.index_length);
      b.str(c.compression);
      b.u64(c.compressed);
      b.u64(c.uncompressed);
      b.end_record(r);
    }
  });
  group(kAttachmentIndex, [&] {
    for (const auto& a : s.attachment_indexes) {
      const auto r = b.begin_record(kAttachmentIndex);
      b.u64(a.offset);
      b.u64(a.length);
      b.u64(a.log_time);
      b.u64(a.create_time);
      b.u64(a.data_size);
      b.str(a.name);
      b.str(a.media_type);
      b.end_record(r);
    }
  });
  const std::uint64_t offsets_start = s.offset + s.out.size();
  for (const auto& [opcode, start, length] : groups) {
    const auto r = b.begin_record(kSummaryOffset);
    b.u8(opcode);
    b.u64(start);
    b.u64(length);
    b.end_record(r);
  }
  // The footer's CRC covers the summary and the footer up to the CRC, its length included.
  b.u8(kFooter);
  b.u64(8 + 8 + 4);
  b.u64(summary_start);
  b.u64(offsets_start);
  b.u32(crc32_of(std::span(s.out).subspan(summary_start - s.offset)));
  b.bytes(kMagic);
  if (auto st = s.write({{s.out}}, false); !st) return st;
  if (::fsync(s.fd) != 0)
    return core::Error{core::ErrorKind::port_io, "cannot sync " + s.path + ": " + std::strerror(errno)};
  return {};
}

std::size_t McapWriter::open_chunk_bytes() const { return s_->chunk.size(); }
std::uint64_t McapWriter::file_bytes() const { return s_->offset; }

}  // namespace lapnav::io
