// The MCAP writer and reader: round trips, and what the reader makes of a file cut at every byte,
// of flipped bits, and of garbage. The ground truth is what the writer was given and where each
// of its chunks ended.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "lapnav/io/mcap.hpp"

namespace lapnav::io {
namespace {

namespace fs = std::filesystem;

struct Sent {
  std::uint16_t channel;
  std::uint32_t sequence;
  std::uint64_t log_time, publish_time;
  std::vector<std::uint8_t> data;
  bool operator==(const Sent&) const = default;
};

struct Collected final : McapVisitor {
  std::vector<McapChannel> channels;
  std::vector<McapSchema> schemas;
  std::vector<Sent> messages;
  std::vector<std::pair<std::string, std::vector<std::uint8_t>>> attachments;
  void schema(const McapSchema& s) override { schemas.push_back(s); }
  void channel(const McapChannel& c) override { channels.push_back(c); }
  void message(const McapChannel& c, const McapMessage& m) override {
    ASSERT_EQ(c.id, m.channel_id);
    messages.push_back({m.channel_id, m.sequence, m.log_time, m.publish_time, {m.data.begin(), m.data.end()}});
  }
  void attachment(const McapAttachment& a) override {
    attachments.emplace_back(a.name, std::vector(a.data.begin(), a.data.end()));
  }
};

class McapTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("test_mcap_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes `chunks` chunks of messages on two channels (one of them schemaless) and an attachment
  // after the first chunk; remembers what each chunk held and where it ended.
  std::string write_file(McapCompression compression, int chunks, std::size_t payload = 40) {
    const std::string path = (dir_ / "f.mcap").string();
    auto w = McapWriter::create(path, {.compression = compression, .zstd_level = 3, .profile = "", .library = "test"});
    EXPECT_TRUE(w) << (w ? "" : w.error().message);
    auto& writer = *w.value();
    const auto schema = writer.add_schema("test.Pose", "jsonschema", {'{', '}'});
    const auto a = writer.add_channel(schema, "/a", "json", {{"k", "v"}});
    const auto b = writer.add_channel(0, "/b", "raw");
    std::mt19937 rng(7);
    std::uint32_t seq = 0;
    for (int c = 0; c < chunks; ++c) {
      std::vector<Sent> in_chunk;
      for (int i = 0; i < 3 + c % 3; ++i) {
        Sent s{i % 2 ? b : a, seq, 1000 + 10ull * seq, 2000 + seq, std::vector<std::uint8_t>(payload + seq % 7)};
        for (auto& x : s.data) x = static_cast<std::uint8_t>(rng());
        ++seq;
        writer.add_message({s.channel, s.sequence, s.log_time, s.publish_time, s.data});
        in_chunk.push_back(std::move(s));
      }
      const std::uint64_t start = writer.file_bytes();
      const std::size_t records = writer.open_chunk_bytes();
      EXPECT_TRUE(writer.flush_chunk());
      chunk_end_.push_back(writer.file_bytes());
      // The chunk record: prefix, four times and sizes, CRC, compression, records.
      if (compression == McapCompression::none) chunk_record_end_.push_back(start + 9 + 8 * 3 + 4 + 4 + 8 + records);
      chunk_messages_.push_back(std::move(in_chunk));
      if (c == 0) {
        const std::vector<std::uint8_t> att{'s', 'c', 'e', 'n', 'e'};
        EXPECT_TRUE(writer.attach({5, 6, "scene.yaml", "application/yaml", att}));
        attachment_end_ = writer.file_bytes();
      }
    }
    EXPECT_TRUE(writer.close());
    return path;
  }

  static std::vector<std::uint8_t> read_bytes(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(f), {}};
  }
  std::string put(const std::vector<std::uint8_t>& bytes) {
    const std::string path = (dir_ / "g.mcap").string();
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    return path;
  }
  // Every message of the chunks whose record ends at or before `cut`.
  std::vector<Sent> expected_before(std::uint64_t cut) const {
    std::vector<Sent> out;
    for (std::size_t c = 0; c < chunk_end_.size(); ++c)
      if (chunk_record_end_[c] <= cut) out.insert(out.end(), chunk_messages_[c].begin(), chunk_messages_[c].end());
    return out;
  }
  std::vector<Sent> all() const {
    std::vector<Sent> out;
    for (const auto& c : chunk_messages_) out.insert(out.end(), c.begin(), c.end());
    return out;
  }

  fs::path dir_;
  std::vector<std::uint64_t> chunk_end_;         // the offset after each chunk and its message indexes
  std::vector<std::uint64_t> chunk_record_end_;  // after each chunk record (uncompressed files)
  std::vector<std::vector<Sent>> chunk_messages_;
  std::uint64_t attachment_end_ = 0;
};

TEST_F(McapTest, RoundTripsEveryMessageChannelSchemaAndAttachment) {
  for (auto compression : {McapCompression::none, McapCompression::zstd}) {
    chunk_end_.clear();
    chunk_record_end_.clear();
    chunk_messages_.clear();
    fs::remove(dir_ / "f.mcap");
    const auto path = write_file(compression, 6);
    Collected got;
    auto r = read_mcap(path, got);
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_TRUE(r.value().whole()) << (r.value().damage.empty() ? "" : r.value().damage[0].what);
    EXPECT_EQ(r.value().library, "test");
    EXPECT_EQ(r.value().chunks, 6u);
    EXPECT_EQ(got.messages, all());
    ASSERT_EQ(got.channels.size(), 2u);  // repeated in every chunk, handed over once
    EXPECT_EQ(got.channels[0].topic, "/a");
    EXPECT_EQ(got.channels[0].metadata.at("k"), "v");
    EXPECT_EQ(got.channels[1].schema_id, 0);
    ASSERT_EQ(got.schemas.size(), 1u);
    EXPECT_EQ(got.schemas[0].name, "test.Pose");
    ASSERT_EQ(got.attachments.size(), 1u);
    EXPECT_EQ(got.attachments[0].first, "scene.yaml");
  }
}

TEST_F(McapTest, AVisitorThatHasWhatItWantedEndsTheReadWithNoDamage) {
  const auto path = write_file(McapCompression::none, 6);
  struct FirstTwoChunks final : McapVisitor {
    void message(const McapChannel&, const McapMessage&) override { ++messages; }
    bool finished() const override { return messages >= 4; }
    int messages = 0;
  } visitor;
  auto r = read_mcap(path, visitor);
  ASSERT_TRUE(r) << r.error().message;
  // The first chunk's 3 messages, then the attachment, then the second chunk's 4: done before the third.
  EXPECT_EQ(visitor.messages, 7);
  EXPECT_EQ(r.value().chunks, 2u);
  EXPECT_TRUE(r.value().damage.empty());
  EXPECT_FALSE(r.value().data_end);
}

TEST_F(McapTest, ACutAtEveryByteKeepsEveryChunkBeforeItAndReportsTheRest) {
  const auto path = write_file(McapCompression::none, 5);
  const auto bytes = read_bytes(path);
  ASSERT_GT(bytes.size(), chunk_end_.back());
  for (std::size_t cut = 8; cut < bytes.size(); ++cut) {
    Collected got;
    auto r = read_mcap(put({bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(cut)}), got);
    ASSERT_TRUE(r) << cut;
    const auto& rep = r.value();
    EXPECT_FALSE(rep.whole()) << cut;
    ASSERT_EQ(got.messages, expected_before(cut)) << "cut at " << cut;
    EXPECT_EQ(got.attachments.size(), cut >= attachment_end_ ? 1u : 0u) << cut;
    ASSERT_FALSE(rep.damage.empty()) << cut;
    // The damage reported ends at the cut, and starts at or after the last whole chunk.
    const auto& d = rep.damage.back();
    EXPECT_EQ(d.offset + d.length, cut) << cut << ": " << d.what;
  }
}

TEST_F(McapTest, AFlippedBitCostsOnlyTheRecordItIsIn) {
  const auto path = write_file(McapCompression::none, 6, 200);
  const auto bytes = read_bytes(path);
  // A bit in every 7th byte of the third chunk's span, one file each.
  const std::uint64_t from = chunk_end_[1], to = chunk_end_[2];
  int flips = 0;
  for (std::uint64_t at = from; at < to; at += 7) {
    auto damaged = bytes;
    damaged[at] ^= static_cast<std::uint8_t>(1u << (at % 8));
    Collected got;
    auto r = read_mcap(put(damaged), got);
    ASSERT_TRUE(r);
    const auto& rep = r.value();
    EXPECT_FALSE(rep.whole()) << at;
    ASSERT_FALSE(rep.damage.empty()) << at;
    // Nothing wrong is returned: what comes back is the whole set less, at most, the third chunk.
    auto expect = all();
    if (got.messages.size() != expect.size()) {
      std::vector<Sent> less;
      for (std::size_t c = 0; c < chunk_messages_.size(); ++c)
        if (c != 2) less.insert(less.end(), chunk_messages_[c].begin(), chunk_messages_[c].end());
      EXPECT_EQ(got.messages, less) << "flip at " << at;
    } else {
      // A flip in a message index (which only the data section's CRC covers) loses no message.
      EXPECT_EQ(got.messages, expect) << at;
      EXPECT_FALSE(rep.data_end) << at;
    }
    ++flips;
  }
  EXPECT_GT(flips, 20);
}

TEST_F(McapTest, AFlippedBitInTheSummaryOrAZeroedTailIsReported) {
  const auto path = write_file(McapCompression::none, 3);
  auto bytes = read_bytes(path);
  auto flipped = bytes;
  flipped[bytes.size() - 20] ^= 0x10;  // in the footer
  Collected got;
  auto r = read_mcap(put(flipped), got);
  ASSERT_TRUE(r);
  EXPECT_TRUE(r.value().data_end);
  EXPECT_FALSE(r.value().summary);
  EXPECT_EQ(got.messages, all());
  // A power cut on a file system that had grown the file but not written it: zeros at the end.
  std::vector<std::uint8_t> zeroed(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(chunk_end_[1]));
  zeroed.resize(zeroed.size() + 4096, 0);
  Collected z;
  auto rz = read_mcap(put(zeroed), z);
  ASSERT_TRUE(rz);
  EXPECT_EQ(z.messages, expected_before(chunk_end_[1]));
  ASSERT_EQ(rz.value().damage.size(), 1u);
  EXPECT_EQ(rz.value().damage[0].offset, chunk_end_[1]);
  EXPECT_EQ(rz.value().damaged_bytes, 4096u);
}

TEST_F(McapTest, RefusesWhatIsNotMcapAndWritesNoFileTwice) {
  Collected got;
  auto r = read_mcap(put({'P', 'K', 3, 4, 0, 0, 0, 0, 0}), got);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("not an MCAP file"), std::string::npos) << r.error().message;
  auto missing = read_mcap((dir_ / "none.mcap").string(), got);
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("cannot open"), std::string::npos);
  const auto path = write_file(McapCompression::none, 1);
  auto again = McapWriter::create(path, {});
  ASSERT_FALSE(again);
  EXPECT_NE(again.error().message.find("File exists"), std::string::npos) << again.error().message;
}

}  // namespace
}  // namespace lapnav::io
