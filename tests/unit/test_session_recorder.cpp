// The session recorder: messages from several threads reach the file whole and in order, a full
// queue drops (counted, and marked in the file) instead of waiting, a folder that exists is
// refused, data is in the file while recording goes on, and a large compressed recording cut at
// random offsets gives back exactly the frames before the cut, each one as it was sent; and a
// tracker sample decodes back as recorded, garbage refused naming its topic.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <numeric>
#include <random>
#include <thread>

#include "lapnav/record/recording_info.hpp"
#include "lapnav/record/session_recorder.hpp"
#include "lapnav/record/tracker_messages.hpp"
#include "lapnav/record/video_messages.hpp"

namespace lapnav::record {
namespace {

namespace fs = std::filesystem;

const Schema kBlob{"test.Blob", "jsonschema", "{}"};

// A message's bytes, from its channel and sequence alone, so a reader can check each one.
std::vector<std::uint8_t> payload(std::uint16_t channel, std::uint32_t sequence, std::size_t size) {
  std::vector<std::uint8_t> b(size);
  std::mt19937 rng(channel * 100003u + sequence);
  for (std::size_t i = 0; i < size; ++i) b[i] = static_cast<std::uint8_t>(i % 64 < 48 ? rng() : i);
  return b;
}

struct Checked final : io::McapVisitor {
  std::map<std::string, std::vector<std::uint32_t>> sequences;
  int wrong = 0;
  std::size_t size = 0;
  void message(const io::McapChannel& c, const io::McapMessage& m) override {
    if (c.topic == kRecorderTopic) return;
    sequences[c.topic].push_back(m.sequence);
    if (!std::equal(m.data.begin(), m.data.end(), payload(c.id, m.sequence, m.data.size()).begin()) ||
        m.data.size() != size || m.log_time != 1000 + m.sequence)
      ++wrong;
  }
};

class SessionRecorderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("test_recorder_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string rec() const { return (dir_ / "rec").string(); }
  fs::path dir_;
};

TEST_F(SessionRecorderTest, MessagesFromSeveralThreadsArriveWholeAndInOrder) {
  auto r = SessionRecorder::start(rec(), {.compression = io::McapCompression::zstd}, "test");
  ASSERT_TRUE(r) << r.error().message;
  auto& recorder = *r.value();
  constexpr std::uint32_t kEach = 400;
  constexpr std::size_t kSize = 3000;
  auto produce = [&](const std::string& topic) {
    const auto ch = recorder.channel(topic, kBlob, "raw");
    for (std::uint32_t s = 0; s < kEach; ++s) EXPECT_TRUE(recorder.record(ch, s, 1000 + s, 0, payload(ch, s, kSize)));
  };
  std::thread a(produce, "/a"), b(produce, "/b");
  a.join();
  b.join();
  const std::string scene = "scene: liver\n";
  EXPECT_TRUE(recorder.attach("scene.yaml", "application/yaml", 5,
                              std::span(reinterpret_cast<const std::uint8_t*>(scene.data()), scene.size())));
  ASSERT_TRUE(recorder.stop());
  EXPECT_EQ(recorder.counters().messages, 2 * kEach);
  EXPECT_EQ(recorder.counters().dropped, 0u);
  Checked got;
  got.size = kSize;
  auto report = io::read_mcap(recorder.path(), got);
  ASSERT_TRUE(report);
  EXPECT_TRUE(report.value().whole());
  EXPECT_EQ(got.wrong, 0);
  std::vector<std::uint32_t> expect(kEach);
  std::iota(expect.begin(), expect.end(), 0u);
  EXPECT_EQ(got.sequences["/a"], expect);
  EXPECT_EQ(got.sequences["/b"], expect);
  auto info = read_recording_info(rec());
  ASSERT_TRUE(info);
  EXPECT_EQ(info.value().attachments, std::vector<std::string>{"scene.yaml"});
  EXPECT_EQ(info.value().streams.at("/a").count, kEach);
  EXPECT_EQ(info.value().streams.at("/a").first_t_ns, 1000);
  EXPECT_EQ(info.value().streams.at("/a").last_t_ns, 1000 + kEach - 1);
}

TEST_F(SessionRecorderTest, AFullQueueDropsCountsAndMarksInsteadOfWaiting) {
  // Every fourth message is larger than the whole queue: it cannot wait, however fast the disk.
  auto r = SessionRecorder::start(rec(), {.queue_bytes = 60'000}, "test");
  ASSERT_TRUE(r);
  auto& recorder = *r.value();
  const auto ch = recorder.channel("/burst", kBlob, "raw");
  int refused = 0;
  for (std::uint32_t s = 0; s < 100; ++s)
    refused += recorder.record(ch, s, 1000 + s, 0, payload(ch, s, s % 4 == 0 ? 100'000 : 1'000)) ? 0 : 1;
  ASSERT_TRUE(recorder.stop());
  const auto c = recorder.counters();
  EXPECT_GE(refused, 25);
  EXPECT_EQ(c.dropped, static_cast<std::uint64_t>(refused));
  EXPECT_EQ(c.messages, 100u - c.dropped);
  auto info = read_recording_info(rec());
  ASSERT_TRUE(info);
  EXPECT_EQ(info.value().dropped, c.dropped);  // the file's own mark
  EXPECT_EQ(info.value().streams.at("/burst").count, c.messages);
  // Marked at the time of the last message dropped: the largest, every fourth, the last at 1096.
  EXPECT_EQ(info.value().streams.at("/lapnav/recorder").last_t_ns, 1096);
  // And after stop, nothing more is taken.
  EXPECT_FALSE(recorder.record(ch, 100, 2000, 0, payload(ch, 100, 10)));
}

TEST_F(SessionRecorderTest, AFolderThatExistsIsNeverWrittenOver) {
  fs::create_directories(rec());
  std::ofstream(rec() + "/session.mcap") << "earlier";
  auto r = SessionRecorder::start(rec(), {}, "test");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, rec() + ": the recording folder exists already; name a new one");
  std::ifstream f(rec() + "/session.mcap");
  std::string kept;
  f >> kept;
  EXPECT_EQ(kept, "earlier");
}

TEST_F(SessionRecorderTest, WhatWasRecordedIsInTheFileWhileRecordingGoesOn) {
  auto r = SessionRecorder::start(rec(), {.chunk_interval = std::chrono::milliseconds(10)}, "test");
  ASSERT_TRUE(r);
  auto& recorder = *r.value();
  const auto ch = recorder.channel("/live", kBlob, "raw");
  ASSERT_TRUE(recorder.record(ch, 0, 1000, 0, payload(ch, 0, 64)));
  // The writer's sync, not the close, puts it there: read the open file until it shows.
  Checked got;
  got.size = 64;
  for (int tries = 0; tries < 500 && got.sequences["/live"].empty(); ++tries) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    got.sequences.clear();
    ASSERT_TRUE(io::read_mcap(recorder.path(), got));
  }
  EXPECT_EQ(got.sequences["/live"], std::vector<std::uint32_t>{0});
  EXPECT_EQ(got.wrong, 0);
  auto open = read_recording_info(rec());
  ASSERT_TRUE(open);
  EXPECT_FALSE(open.value().report.whole());  // not closed yet
  ASSERT_TRUE(recorder.stop());
}

TEST_F(SessionRecorderTest, ALargeRecordingCutAtRandomOffsetsGivesBackTheFramesBeforeTheCut) {
  camera::Negotiated mode{.fourcc = camera::fourcc_from_name("YUYV"), .width = 320, .height = 240, .bytesperline = 640};
  mode.fps = 25;
  std::vector<std::vector<std::uint8_t>> sent;
  {
    auto r = SessionRecorder::start(rec(), {.chunk_bytes = 200'000, .compression = io::McapCompression::zstd}, "test");
    ASSERT_TRUE(r);
    const auto ch = video_channel(*r.value(), mode);
    for (std::uint32_t s = 0; s < 160; ++s) {
      sent.push_back(payload(1, s, 640 * 240));
      camera::Frame f{.t_capture_ns = 40'000'000ll * s, .t_dequeued_ns = 40'000'000ll * s + 3'000'000, .sequence = s};
      f.fourcc = mode.fourcc, f.width = 320, f.height = 240, f.bytesperline = 640;
      f.data = sent.back();
      ASSERT_TRUE(record_frame(*r.value(), ch, f));
    }
    ASSERT_TRUE(r.value()->stop());
  }
  const std::string path = rec() + "/session.mcap";
  std::ifstream in(path, std::ios::binary);
  const std::vector<char> bytes{std::istreambuf_iterator<char>(in), {}};
  std::mt19937_64 rng(11);
  struct Frames final : io::McapVisitor {
    std::map<std::uint16_t, std::string> schemas;
    std::vector<camera::Frame> frames;
    std::vector<std::vector<std::uint8_t>> data;
    int bad = 0;
    void schema(const io::McapSchema& s) override { schemas[s.id] = s.name; }
    void message(const io::McapChannel& c, const io::McapMessage& m) override {
      if (c.topic != kImageTopic) return;
      auto f = decode_video_message(schemas[c.schema_id], c, m);
      if (!f) return void(++bad);
      frames.push_back(f.value());
      data.emplace_back(f.value().data.begin(), f.value().data.end());
    }
  };
  std::size_t previous = 0;
  std::vector<std::uint64_t> cuts;
  for (int i = 0; i < 50; ++i) cuts.push_back(8 + rng() % (bytes.size() - 8));
  std::sort(cuts.begin(), cuts.end());
  for (auto cut : cuts) {
    const std::string part = (dir_ / "cut.mcap").string();
    std::ofstream(part, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(cut));
    Frames got;
    auto report = io::read_mcap(part, got);
    ASSERT_TRUE(report);
    EXPECT_EQ(got.bad, 0);
    // The frames back are 0..k-1, each as sent, and k never shrinks as the cut moves later.
    for (std::size_t k = 0; k < got.frames.size(); ++k) {
      ASSERT_EQ(got.frames[k].sequence, k) << cut;
      EXPECT_EQ(got.frames[k].t_capture_ns, 40'000'000ll * static_cast<std::int64_t>(k));
      EXPECT_EQ(got.frames[k].t_dequeued_ns, 40'000'000ll * static_cast<std::int64_t>(k) + 3'000'000);
      EXPECT_EQ(got.frames[k].width, 320u);
      ASSERT_EQ(got.data[k], sent[k]) << "frame " << k << " of a file cut at " << cut;
    }
    EXPECT_GE(got.frames.size(), previous);
    previous = got.frames.size();
    const std::uint64_t damage_end = report.value().damage.back().offset + report.value().damage.back().length;
    EXPECT_EQ(damage_end, cut);
  }
  EXPECT_GT(previous, 130u);
}

}  // namespace
}  // namespace lapnav::record

namespace lapnav::record {
namespace {

TEST(VideoMessages, AChannelsModeIsReadStrictlyAndGarbageIsRefusedByTopic) {
  io::McapChannel c;
  c.topic = kImageTopic;
  c.metadata = {{"format", "YUYV"}, {"width", "768"}, {"height", "576"}, {"fps", "25"}};
  auto mode = video_channel_mode(c);
  ASSERT_TRUE(mode) << mode.error().message;
  EXPECT_EQ(mode.value().fourcc, camera::fourcc_from_name("YUYV"));
  EXPECT_EQ(mode.value().width, 768u);
  EXPECT_EQ(mode.value().height, 576u);
  EXPECT_EQ(mode.value().fps, 25.0);
  for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{{"format", "YUYVX"},
                                                                                   {"width", "768px"},
                                                                                   {"height", "-5"},
                                                                                   {"fps", "nan"},
                                                                                   {"fps", "25 fps"},
                                                                                   {"fps", "0"}}) {
    io::McapChannel bad = c;
    bad.metadata[key] = value;
    auto refused = video_channel_mode(bad);
    ASSERT_FALSE(refused) << key << "=" << value;
    EXPECT_EQ(refused.error().message,
              "/camera/image: the channel does not name the video's format, width, height and rate");
  }
  c.metadata.erase("fps");
  EXPECT_FALSE(video_channel_mode(c));
}

TEST(TrackerMessages, ASampleDecodesAsRecordedAndGarbageIsRefusedByTopic) {
  const io::McapChannel c{.id = 1, .schema_id = 1, .topic = "/tracker/0A", .message_encoding = "json"};
  auto decode = [&](const std::string& text) {
    const io::McapMessage m{1, 7, 1000, 1500,
                            std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size())};
    return sample_from_message(c, m);
  };
  auto ok = decode(R"({"t_ns":1000,"tool":"0A","status":"ok","x_mm":1.5,"y_mm":-2,"z_mm":3,)"
                   R"("qw":1,"qx":0,"qy":0,"qz":0,"quality":0.05,"frame":7})");
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_EQ(ok.value().t_sample_ns, 1000);
  EXPECT_EQ(ok.value().t_receive_ns, 1500);
  EXPECT_EQ(ok.value().device_frame, 7u);
  EXPECT_EQ(ok.value().position_mm, Eigen::Vector3d(1.5, -2, 3));
  EXPECT_EQ(*ok.value().quality, 0.05);
  for (const char* bad :
       {"not json", R"({"tool":"0A","status":"fine"})", R"({"tool":"0A","status":"ok","qw":2,"qx":0,"qy":0,"qz":0})",
        R"({"tool":"0A","status":"ok","x_mm":1e400,"y_mm":0,"z_mm":0})"}) {
    auto r = decode(bad);
    ASSERT_FALSE(r) << bad;
    EXPECT_TRUE(r.error().message.starts_with("/tracker/0A: ")) << r.error().message;
  }
}

}  // namespace
}  // namespace lapnav::record
