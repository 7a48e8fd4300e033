#include "lapnav/record/session_recorder.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <filesystem>
#include <fstream>
#include <iterator>

namespace lapnav::record {

namespace {

// The recorder's own messages: how many were dropped so far, marked where the drops happened.
const Schema kRecorderSchema{"lapnav.RecorderStatus", "jsonschema",
                             R"({"type":"object","properties":{"dropped":{"type":"integer"}}})"};

std::vector<std::uint8_t> bytes_of(const std::string& s) { return {s.begin(), s.end()}; }

// The pool is searched on the real-time threads: after a stall returned many small buffers at
// once, those beyond this are freed rather than kept.
constexpr std::size_t kMaxPooledBuffers = 512;

}  // namespace

core::Result<std::unique_ptr<SessionRecorder>> SessionRecorder::start(const std::string& dir, RecorderOptions options,
                                                                      const std::string& library) {
  // mkdir itself refuses a folder that exists: a recording is never written over.
  if (::mkdir(dir.c_str(), 0755) != 0)
    return core::invalid(dir, errno == EEXIST
                                  ? "the recording folder exists already; name a new one"
                                  : std::string("cannot create the recording folder: ") + std::strerror(errno));
  const std::string path = (std::filesystem::path(dir) / kRecordingFile).string();
  auto writer = io::McapWriter::create(
      path, {.compression = options.compression, .zstd_level = options.zstd_level, .profile = "", .library = library});
  if (!writer) return writer.error();
  std::unique_ptr<SessionRecorder> r(new SessionRecorder(std::move(writer.value()), path, options));
  r->events_channel_ = r->channel(kRecorderTopic, kRecorderSchema, "json");
  r->thread_ = std::thread([p = r.get()] { p->writer_loop(); });
  return r;
}

SessionRecorder::SessionRecorder(std::unique_ptr<io::McapWriter> writer, std::string path, RecorderOptions options)
    : writer_(std::move(writer)), path_(std::move(path)), options_(options) {}

SessionRecorder::~SessionRecorder() { (void)stop(); }

SessionRecorder::ChannelId SessionRecorder::channel(const std::string& topic, const Schema& schema,
                                                    const std::string& message_encoding,
                                                    std::map<std::string, std::string> metadata) {
  std::lock_guard lock(mutex_);
  Item item{.kind = Item::kChannel, .channel_id = ++channels_};
  item.topic = topic;
  item.encoding = message_encoding;
  item.schema = schema;
  item.metadata = std::move(metadata);
  queue_.push_back(std::move(item));
  wake_.notify_one();
  return channels_;
}

void SessionRecorder::reserve(std::size_t size, std::size_t count) {
  std::lock_guard lock(mutex_);
  queue_.push_back({.kind = Item::kReserve, .sequence = static_cast<std::uint32_t>(count), .reserve_bytes = size});
  wake_.notify_one();
}

void SessionRecorder::fill_pool(std::size_t size, std::size_t count) {
  std::vector<std::vector<std::uint8_t>> made;
  for (std::size_t i = 0; i < count && (i + 1) * size <= options_.queue_bytes; ++i)
    made.emplace_back(size);  // zero-filled: every page touched
  {
    std::lock_guard lock(mutex_);
    for (auto& b : made) {
      if (pooled_bytes_ + b.capacity() > options_.queue_bytes) break;
      pooled_bytes_ += b.capacity();
      pool_.push_back(std::move(b));
    }
  }
  // A chunk is closed once it reaches chunk_bytes: at most that and one more message.
  writer_->reserve_chunk(options_.chunk_bytes + size);
}

std::optional<std::vector<std::uint8_t>> SessionRecorder::acquire(std::size_t size, std::int64_t log_ns) {
  std::lock_guard lock(mutex_);
  if (error_ || stopping_) return std::nullopt;
  if (queued_bytes_ + size > options_.queue_bytes) {
    ++counters_.dropped;
    last_drop_log_ns_ = log_ns;
    wake_.notify_one();
    return std::nullopt;
  }
  queued_bytes_ += size;
  // The smallest pooled buffer that fits and is not much larger: a sample must not take a
  // frame's buffer, or the next frame would allocate one more.
  const std::size_t largest = std::max<std::size_t>(4 * size, std::size_t{64} << 10);
  auto best = pool_.end();
  for (auto it = pool_.begin(); it != pool_.end(); ++it)
    if (it->capacity() >= size && it->capacity() <= largest &&
        (best == pool_.end() || it->capacity() < best->capacity()))
      best = it;
  if (best == pool_.end()) return std::vector<std::uint8_t>(size);
  std::vector<std::uint8_t> b = std::move(*best);
  *best = std::move(pool_.back());
  pool_.pop_back();
  pooled_bytes_ -= b.capacity();
  b.resize(size);
  return b;
}

void SessionRecorder::queue_message(ChannelId channel, std::uint32_t sequence, std::int64_t log_ns,
                                    std::int64_t publish_ns, std::vector<std::uint8_t> data) {
  std::lock_guard lock(mutex_);
  queue_.push_back({.kind = Item::kMessage,
                    .channel_id = channel,
                    .sequence = sequence,
                    .log_ns = log_ns,
                    .publish_ns = publish_ns,
                    .data = std::move(data)});
  wake_.notify_one();
}

bool SessionRecorder::attach(const std::string& name, const std::string& media_type, std::int64_t t_ns,
                             std::span<const std::uint8_t> data) {
  std::lock_guard lock(mutex_);
  if (error_ || stopping_) return false;
  Item item{.kind = Item::kAttachment, .log_ns = t_ns, .data = {data.begin(), data.end()}};
  item.name = name;
  item.media_type = media_type;
  queue_.push_back(std::move(item));
  wake_.notify_one();
  return true;
}

core::Status SessionRecorder::write(Item& item) {
  switch (item.kind) {
    case Item::kChannel: {
      std::uint16_t schema_id = 0;  // none, for an empty name
      for (std::size_t i = 0; i < schema_names_.size(); ++i)
        if (schema_names_[i] == item.schema.name) schema_id = static_cast<std::uint16_t>(i + 1);
      if (schema_id == 0 && !item.schema.name.empty()) {
        schema_id = writer_->add_schema(item.schema.name, item.schema.encoding, bytes_of(item.schema.text));
        schema_names_.push_back(item.schema.name);
      }
      writer_->add_channel(schema_id, item.topic, item.encoding, item.metadata);
      return {};
    }
    case Item::kMessage:
      writer_->add_message({item.channel_id, item.sequence, static_cast<std::uint64_t>(item.log_ns),
                            static_cast<std::uint64_t>(item.publish_ns), item.data});
      return {};
    case Item::kReserve: fill_pool(item.reserve_bytes, item.sequence); return {};
    case Item::kAttachment:
      return writer_->attach({static_cast<std::uint64_t>(item.log_ns), static_cast<std::uint64_t>(item.log_ns),
                              item.name, item.media_type, item.data});
  }
  return {};
}

core::Status SessionRecorder::mark_drops() {
  std::uint64_t dropped = 0;
  std::int64_t at = 0;
  {
    std::lock_guard lock(mutex_);
    dropped = counters_.dropped;
    at = last_drop_log_ns_;
  }
  if (dropped == dropped_marked_) return {};
  dropped_marked_ = dropped;
  const std::string text = R"({"dropped":)" + std::to_string(dropped) + "}";
  writer_->add_message({events_channel_, 0, static_cast<std::uint64_t>(at), 0,
                        std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size())});
  return {};
}

void SessionRecorder::fail(const core::Error& error) {
  std::lock_guard lock(mutex_);
  if (!error_)
    error_ =
        core::Error{error.kind, "the recording stopped: " + error.message + "; what was written before stays readable"};
}

void SessionRecorder::writer_loop() {
  using Clock = std::chrono::steady_clock;
  auto next_chunk = Clock::now() + options_.chunk_interval, next_sync = Clock::now() + options_.sync_interval;
  std::deque<Item> batch;
  for (;;) {
    bool stopping = false;
    {
      std::unique_lock lock(mutex_);
      wake_.wait_until(lock, std::min(next_chunk, next_sync), [&] { return stopping_ || !queue_.empty(); });
      batch.swap(queue_);
      stopping = stopping_;
    }
    bool failed = false;
    {
      std::lock_guard lock(mutex_);
      failed = error_.has_value();
    }
    std::size_t freed = 0;
    for (auto& item : batch) {
      if (!failed) {
        if (auto st = write(item); !st) {
          fail(st.error());
          failed = true;
        }
        if (!failed && writer_->open_chunk_bytes() >= options_.chunk_bytes) {
          if (auto st = writer_->flush_chunk(); !st) fail(st.error()), failed = true;
        }
      }
      if (item.kind == Item::kMessage) freed += item.data.size();
    }
    {
      std::lock_guard lock(mutex_);
      queued_bytes_ -= freed;
      if (!failed)
        counters_.messages += static_cast<std::uint64_t>(
            std::count_if(batch.begin(), batch.end(), [](const Item& i) { return i.kind == Item::kMessage; }));
      for (auto& item : batch) {
        if (item.kind != Item::kMessage || pool_.size() >= kMaxPooledBuffers ||
            pooled_bytes_ + item.data.capacity() > options_.queue_bytes)
          continue;
        pooled_bytes_ += item.data.capacity();
        pool_.push_back(std::move(item.data));
      }
    }
    batch.clear();
    const auto now = Clock::now();
    if (!failed && (stopping || now >= next_chunk || now >= next_sync)) {
      core::Status st = mark_drops();
      if (st) st = writer_->flush_chunk();
      if (st && now >= next_sync) {
        st = writer_->sync();
        next_sync = now + options_.sync_interval;
      }
      if (!st) fail(st.error()), failed = true;
      next_chunk = now + options_.chunk_interval;
    }
    {
      std::lock_guard lock(mutex_);
      counters_.file_bytes = writer_->file_bytes();
    }
    if (stopping) {
      if (!failed)
        if (auto st = writer_->close(); !st) fail(st.error());
      return;
    }
  }
}

core::Status SessionRecorder::stop() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    wake_.notify_one();
  }
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(mutex_);
  counters_.file_bytes = writer_->file_bytes();
  if (error_) return *error_;
  return {};
}

std::optional<std::string> SessionRecorder::stopped_why() const {
  std::lock_guard lock(mutex_);
  if (error_) return error_->message;
  return std::nullopt;
}

RecorderCounters SessionRecorder::counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

core::Status attach_file(SessionRecorder& recorder, const std::string& path, const std::string& media_type,
                         std::int64_t t_ns) {
  std::ifstream in(path, std::ios::binary);
  const std::vector<std::uint8_t> bytes{std::istreambuf_iterator<char>(in), {}};
  if (!in.good() && !in.eof()) return core::invalid(path, "cannot read it to attach to the recording");
  if (!recorder.attach(std::filesystem::path(path).filename().string(), media_type, t_ns, bytes))
    return core::invalid(path, "not attached: the recording has stopped");
  return {};
}

}  // namespace lapnav::record
