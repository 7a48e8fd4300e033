// MCAP writer: the data section as chunks with their message indexes, then the data end, the
// summary (schemas, channels, statistics, chunk and attachment indexes, their offsets) and the
// footer, as the MCAP specification lays them out.
#include <fcntl.h>
#include <limits.h>
#include <sys/uio.h>
#include <unistd.h>
#include <zstd.h>

#include <cerrno>
#include <cstdio>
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
  std::vector<std::uint8_t> chunk, compressed, out, index, chunk_index;
  std::uint64_t chunk_start = 0, chunk_end = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_messages;
  std::set<std::uint16_t> chunk_schemas;
  ZSTD_CCtx* zstd = nullptr;
  // The file: bytes written, the data section's running CRC, what the summary indexes.
  std::uint64_t offset = 0;
  std::uint32_t data_crc = 0;
  // Each chunk's index record, kept in an anonymous file until the summary takes it, so that
  // memory stays flat however long the recording.
  std::FILE* chunk_index_file = nullptr;
  std::uint32_t chunks = 0, summary_crc = 0;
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
  enum class Crc { data, summary, none };  // which running CRC the bytes go into
  core::Status write(std::initializer_list<Part> parts, Crc crc = Crc::data) {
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
    if (crc != Crc::none) {
      std::uint32_t& running = crc == Crc::data ? data_crc : summary_crc;
      for (const auto& p : parts)
        running =
            p.crc_known
                ? static_cast<std::uint32_t>(::crc32_combine(running, p.crc, static_cast<z_off_t>(p.bytes.size())))
                : crc32_of(p.bytes, running);
    }
    offset += total;
    return {};
  }
};

McapWriter::McapWriter(std::unique_ptr<State> state) : s_(std::move(state)) {}

McapWriter::~McapWriter() {
  if (s_->zstd) ZSTD_freeCCtx(s_->zstd);
  if (s_->chunk_index_file) std::fclose(s_->chunk_index_file);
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
  s->chunk_index_file = std::tmpfile();
  if (!s->chunk_index_file) {
    ::close(fd);
    return core::invalid(path, std::string("cannot make a file for its chunk index: ") + std::strerror(errno));
  }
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
  // The chunk index for the summary, with where each channel's message index will lie.
  s.chunk_index.clear();
  RecordBuilder ci(s.chunk_index);
  const auto cr = ci.begin_record(kChunkIndex);
  ci.u64(s.chunk_start);
  ci.u64(s.chunk_end);
  ci.u64(s.offset);
  ci.u64(chunk_length);
  const auto offsets = ci.begin_u32_length();
  s.index.clear();
  RecordBuilder x(s.index);
  for (const auto& [channel, entries] : s.chunk_messages) {
    ci.u16(channel);
    ci.u64(s.offset + chunk_length + s.index.size());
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
  ci.end_u32_length(offsets);
  ci.u64(s.index.size());
  ci.str(compression);
  ci.u64(records.size());
  ci.u64(s.chunk.size());
  ci.end_record(cr);
  const bool raw = !s.zstd;
  if (auto st = s.write({{s.out}, {records, plain_crc, raw}, {s.index}}); !st) return st;
  if (std::fwrite(s.chunk_index.data(), 1, s.chunk_index.size(), s.chunk_index_file) != s.chunk_index.size()) {
    s.failed =
        core::Error{core::ErrorKind::port_io, "cannot keep the chunk index of " + s.path + ": " + std::strerror(errno)};
    return *s.failed;
  }
  ++s.chunks;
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
  if (auto st = s.write({{s.out}}, State::Crc::none); !st) return st;
  // The summary, written as it is made, its CRC running: groups of one opcode's records each.
  const std::uint64_t summary_start = s.offset;
  std::vector<std::tuple<std::uint8_t, std::uint64_t, std::uint64_t>> groups;
  auto group = [&](std::uint8_t opcode, auto&& write_records) -> core::Status {
    const std::uint64_t start = s.offset;
    if (auto st = write_records(); !st) return st;
    if (s.offset > start) groups.emplace_back(opcode, start, s.offset - start);
    return {};
  };
  auto built = [&](auto&& records) {
    return [&s, records] {
      s.out.clear();
      records();
      return s.write({{s.out}}, State::Crc::summary);
    };
  };
  if (auto st = group(kSchema, built([&] {
                        for (const auto& x : s.schemas) schema_record(b, x);
                      }));
      !st)
    return st;
  if (auto st = group(kChannel, built([&] {
                        for (const auto& x : s.channels) channel_record(b, x);
                      }));
      !st)
    return st;
  if (auto st = group(kStatistics, built([&] {
                        const auto r = b.begin_record(kStatistics);
                        b.u64(s.messages);
                        b.u16(static_cast<std::uint16_t>(s.schemas.size()));
                        b.u32(static_cast<std::uint32_t>(s.channels.size()));
                        b.u32(static_cast<std::uint32_t>(s.attachment_indexes.size()));
                        b.u32(0);
                        b.u32(s.chunks);
                        b.u64(s.first_time);
                        b.u64(s.last_time);
                        const auto m = b.begin_u32_length();
                        for (const auto& [channel, n] : s.channel_counts) {
                          b.u16(channel);
                          b.u64(n);
                        }
                        b.end_u32_length(m);
                        b.end_record(r);
                      }));
      !st)
    return st;
  if (auto st = group(kChunkIndex,
                      [&]() -> core::Status {
                        std::rewind(s.chunk_index_file);
                        std::vector<std::uint8_t> block(1 << 20);
                        for (std::size_t n; (n = std::fread(block.data(), 1, block.size(), s.chunk_index_file)) > 0;)
                          if (auto written = s.write({{std::span(block).first(n)}}, State::Crc::summary); !written)
                            return written;
                        return {};
                      });
      !st)
    return st;
  if (auto st = group(kAttachmentIndex, built([&] {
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
                      }));
      !st)
    return st;
  s.out.clear();
  const std::uint64_t offsets_start = s.offset;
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
  b.u32(crc32_of(s.out, s.summary_crc));
  b.bytes(kMagic);
  if (auto st = s.write({{s.out}}, State::Crc::none); !st) return st;
  if (::fsync(s.fd) != 0)
    return core::Error{core::ErrorKind::port_io, "cannot sync " + s.path + ": " + std::strerror(errno)};
  return {};
}

void McapWriter::reserve_chunk(std::size_t bytes) {
  auto& chunk = s_->chunk;
  if (chunk.capacity() >= bytes) return;
  const std::size_t n = chunk.size();
  chunk.resize(bytes);  // zero-filled: every page touched
  chunk.resize(n);
}

std::size_t McapWriter::open_chunk_bytes() const { return s_->chunk.size(); }
std::uint64_t McapWriter::file_bytes() const { return s_->offset; }

}  // namespace lapnav::io
