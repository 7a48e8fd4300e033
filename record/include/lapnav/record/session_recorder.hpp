#pragma once
// A session's recording (docs/recording.md): one MCAP file in a folder of its own, written by a
// thread of its own from a bounded queue. The real-time threads only copy a message into a
// pooled buffer and queue it; when the queue is full the message is dropped, counted, and the
// drop is marked in the file. The writer closes a chunk and writes it every `chunk_interval`
// (then it survives the process being killed) and syncs the file (fdatasync) every
// `sync_interval` (then it survives a power cut).
// A failed write (a full disk) stops the recording with one sentence; the file is cut back to
// its last whole record and stays readable.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstring>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "lapnav/core/result.hpp"
#include "lapnav/io/mcap.hpp"

namespace lapnav::record {

inline constexpr const char* kRecordingFile = "session.mcap";
// The recorder's own stream: {"dropped": N}, the messages dropped so far, where drops happened.
inline constexpr const char* kRecorderTopic = "/lapnav/recorder";

struct RecorderOptions {
  std::size_t queue_bytes = std::size_t{256} << 20;  // what may wait for the disk
  std::chrono::milliseconds chunk_interval{20};
  std::chrono::milliseconds sync_interval{50};
  std::size_t chunk_bytes = std::size_t{8} << 20;  // a chunk is closed sooner when it reaches this
  io::McapCompression compression = io::McapCompression::none;
  int zstd_level = 1;
};

// A channel's schema: `encoding` as MCAP names it (ros2msg, jsonschema), `text` its definition;
// an empty name is no schema (the messages are bytes the channel's encoding names).
struct Schema {
  std::string name, encoding, text;
};

struct RecorderCounters {
  std::uint64_t messages = 0;  // written to the file
  std::uint64_t dropped = 0;   // refused because the queue was full
  std::uint64_t file_bytes = 0;
};

class SessionRecorder {
 public:
  using ChannelId = std::uint16_t;

  // Creates `dir` (which must not exist) and its recording, and starts the writer thread.
  static core::Result<std::unique_ptr<SessionRecorder>> start(const std::string& dir, RecorderOptions options,
                                                              const std::string& library);
  ~SessionRecorder();  // stops, as stop() does
  SessionRecorder(const SessionRecorder&) = delete;
  SessionRecorder& operator=(const SessionRecorder&) = delete;

  // Any thread. Channels with the same schema name share its record.
  ChannelId channel(const std::string& topic, const Schema& schema, const std::string& message_encoding,
                    std::map<std::string, std::string> metadata = {});

  // Has the writer thread fill the buffer pool with `count` buffers of `size` bytes, their pages
  // touched, so that the real-time threads' messages of that size allocate nothing (within
  // queue_bytes), and make room for a full chunk of them. The caller does not wait for it.
  void reserve(std::size_t size, std::size_t count);

  // Any thread, never waiting on the disk: `fill` writes exactly `size` bytes into the buffer it
  // is given. False when the message was dropped (queue full) or the recording has stopped.
  template <class Fill>
  bool record_with(ChannelId channel, std::uint32_t sequence, std::int64_t log_ns, std::int64_t publish_ns,
                   std::size_t size, Fill&& fill) {
    auto buffer = acquire(size, log_ns);
    if (!buffer) return false;
    fill(std::span<std::uint8_t>(buffer->data(), size));
    queue_message(channel, sequence, log_ns, publish_ns, std::move(*buffer));
    return true;
  }
  bool record(ChannelId channel, std::uint32_t sequence, std::int64_t log_ns, std::int64_t publish_ns,
              std::span<const std::uint8_t> data) {
    return record_with(channel, sequence, log_ns, publish_ns, data.size(), [&](std::span<std::uint8_t> out) {
      if (!data.empty()) std::memcpy(out.data(), data.data(), data.size());
    });
  }
  // A file kept whole in the recording (a scene, a calibration), as an MCAP attachment.
  bool attach(const std::string& name, const std::string& media_type, std::int64_t t_ns,
              std::span<const std::uint8_t> data);

  // Writes what is queued and closes the file. The sentence that stopped the recording early, if one did.
  core::Status stop();
  // Why the recording stopped early, while it runs.
  std::optional<std::string> stopped_why() const;
  RecorderCounters counters() const;
  const std::string& path() const { return path_; }

 private:
  struct Item {
    enum Kind { kMessage, kChannel, kAttachment, kReserve } kind = kMessage;
    ChannelId channel_id = 0;
    std::uint32_t sequence = 0;
    std::int64_t log_ns = 0, publish_ns = 0;
    std::size_t reserve_bytes = 0;  // kReserve: the buffers' size (`sequence` their count)
    std::vector<std::uint8_t> data;
    std::string topic, encoding, name, media_type;
    std::map<std::string, std::string> metadata;
    Schema schema;
  };

  SessionRecorder(std::unique_ptr<io::McapWriter> writer, std::string path, RecorderOptions options);
  std::optional<std::vector<std::uint8_t>> acquire(std::size_t size, std::int64_t log_ns);
  void queue_message(ChannelId channel, std::uint32_t sequence, std::int64_t log_ns, std::int64_t publish_ns,
                     std::vector<std::uint8_t> data);
  void writer_loop();
  core::Status write(Item& item);
  core::Status mark_drops();
  void fill_pool(std::size_t size, std::size_t count);  // the writer thread
  void fail(const core::Error& error);

  std::unique_ptr<io::McapWriter> writer_;  // the writer thread's alone
  std::string path_;
  RecorderOptions options_;
  std::vector<std::string> schema_names_;  // the writer thread's: schema ids by name
  ChannelId events_channel_ = 0;
  std::uint64_t dropped_marked_ = 0;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Item> queue_;
  std::vector<std::vector<std::uint8_t>> pool_;  // buffers back from the writer
  std::size_t queued_bytes_ = 0, pooled_bytes_ = 0;
  ChannelId channels_ = 0;
  RecorderCounters counters_;
  std::int64_t last_drop_log_ns_ = 0;  // the drops are marked at the last dropped message's time
  std::optional<core::Error> error_;
  bool stopping_ = false;
  std::thread thread_;
};

// Attaches the file at `path` whole, under its file name (a scene, a device file, a calibration).
core::Status attach_file(SessionRecorder& recorder, const std::string& path, const std::string& media_type,
                         std::int64_t t_ns);

}  // namespace lapnav::record
