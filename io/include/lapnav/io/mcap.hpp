#pragma once
// MCAP files (docs/formats.md "Recordings"), after the public MCAP specification: an append-only
// container of chunks, each with the CRC-32 of its records. The writer puts every message in a
// chunk and repeats in each chunk the schemas and channels its messages use, so that each chunk
// can be read alone after the ones before it are damaged. The reader walks the data section
// record by record, returns only messages of chunks whose CRC matches, and on damage (a cut, a
// flipped bit) reports the bytes it skipped and goes on at the next record that verifies.
#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "lapnav/core/result.hpp"

namespace lapnav::io {

struct McapSchema {
  std::uint16_t id = 0;
  std::string name, encoding;
  std::vector<std::uint8_t> data;
};

struct McapChannel {
  std::uint16_t id = 0, schema_id = 0;
  std::string topic, message_encoding;
  std::map<std::string, std::string> metadata;
};

// Times in ns on the clock the file's writer names (here the host's CLOCK_MONOTONIC).
struct McapMessage {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0, publish_time = 0;
  std::span<const std::uint8_t> data;
};

struct McapAttachment {
  std::uint64_t log_time = 0, create_time = 0;
  std::string name, media_type;
  std::span<const std::uint8_t> data;
};

enum class McapCompression { none, zstd };

struct McapWriterOptions {
  McapCompression compression = McapCompression::none;
  int zstd_level = 1;
  std::string profile, library;
};

// Writes one file; not thread-safe. Messages collect in the open chunk; flush_chunk() writes it
// (write(2) only), sync() makes what was written durable (fdatasync). A failed write cuts the
// file back to its last whole record and the writer refuses everything after.
class McapWriter {
 public:
  // Creates `path`, which must not exist.
  static core::Result<std::unique_ptr<McapWriter>> create(const std::string& path, McapWriterOptions options);
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  std::uint16_t add_schema(std::string name, std::string encoding, std::vector<std::uint8_t> data);
  std::uint16_t add_channel(std::uint16_t schema_id, std::string topic, std::string message_encoding,
                            std::map<std::string, std::string> metadata = {});
  void add_message(const McapMessage& message);
  core::Status attach(const McapAttachment& attachment);  // flushes the open chunk first
  core::Status flush_chunk();
  core::Status sync();
  // Flushes, writes the data end, the summary and the footer, and syncs. Nothing may follow.
  core::Status close();

  // Makes room in the open chunk for `bytes`, its pages touched, so that filling it later grows
  // no memory.
  void reserve_chunk(std::size_t bytes);
  std::size_t open_chunk_bytes() const;
  std::uint64_t file_bytes() const;

 private:
  struct State;
  explicit McapWriter(std::unique_ptr<State> state);
  std::unique_ptr<State> s_;
};

// A stretch of the file the reader could not use, and why.
struct McapDamage {
  std::uint64_t offset = 0, length = 0;
  std::string what;
};

struct McapReadReport {
  std::string profile, library;
  std::uint64_t file_bytes = 0;
  std::uint64_t chunks = 0, messages = 0, attachments = 0;
  std::vector<McapDamage> damage;
  std::uint64_t damaged_bytes = 0;
  bool data_end = false;  // the data section's end record was reached and its CRC matched
  bool summary = false;   // the summary, footer and closing magic are there and the summary's CRC matched
  bool whole() const { return damage.empty() && data_end && summary; }
};

// What a read hands over, in file order; a message's channel (and that channel's schema) is
// always handed over before it. Spans live until the call returns.
class McapVisitor {
 public:
  virtual ~McapVisitor() = default;
  virtual void schema(const McapSchema&) {}
  virtual void channel(const McapChannel&) {}
  virtual void message(const McapChannel&, const McapMessage&) {}
  virtual void attachment(const McapAttachment&) {}
  // True: the read ends before the next record, as a whole read would at the file's end.
  virtual bool finished() const { return false; }
};

// Reads every whole record of the file. An error only when the file cannot be read or is not
// MCAP; damage is in the report.
core::Result<McapReadReport> read_mcap(const std::string& path, McapVisitor& visitor);

}  // namespace lapnav::io
