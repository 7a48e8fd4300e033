// The codecs against real recordings: IGSTK's byte logs of an Aurora, a Polaris (TX and
// binary BX) and a two-bird Flock of Birds (docs/formats.md "IGSTK serial captures").
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <string>

#include "lapnav/emtracker/bird_codec.hpp"
#include "lapnav/emtracker/ndi_codec.hpp"
#include "lapnav/io/serial_capture.hpp"

namespace ndi = lapnav::emtracker::ndi;
namespace bird = lapnav::emtracker::bird;
namespace fs = std::filesystem;
using lapnav::io::CaptureEncoding;

namespace {
const fs::path kStreams = fs::path(LAPNAV_SHARED_DATA) / "serial/igstk_ndi_ascension_streams";

#define REQUIRE_DATA() \
  if (!fs::exists(kStreams)) GTEST_SKIP() << "needs the data set " << kStreams.string()

std::string as_text(const std::vector<std::uint8_t>& b) { return {b.begin(), b.end()}; }

struct NdiTally {
  int ascii_ok = 0, ascii_bad = 0, tx_ok = 0, tx_bad = 0, bx_ok = 0, bx_bad = 0, handles = 0, unterminated = 0;
};

// Frames every reply of each exchange with the driver's framer (a reply may arrive in
// several chunks, or be followed by a spontaneous RESET) and decodes it with the reply
// option of its command.
NdiTally decode_ndi_capture(const lapnav::io::SerialCapture& cap) {
  NdiTally t;
  for (const auto& ex : cap.exchanges) {
    const std::string cmd = as_text(ex.command);
    const bool tracking = cmd.rfind("TX", 0) == 0 || cmd.rfind("BX", 0) == 0;
    std::uint32_t option = 0x0001;
    if (tracking && cmd.size() >= 7) ndi::parse_hex(cmd.substr(3, 4), option);
    ndi::ReplyFramer framer;
    const auto reply = ex.reply();
    std::size_t fed = 0;
    while (fed < reply.size()) {
      auto space = framer.free_space();
      const std::size_t n = std::min(space.size(), reply.size() - fed);
      std::copy_n(reply.begin() + static_cast<long>(fed), n, space.begin());
      framer.commit(n);
      fed += n;
      for (auto f = framer.next(); f.kind != ndi::ReplyFramer::Kind::none; f = framer.next()) {
        ndi::TrackingReply tr;
        if (f.kind == ndi::ReplyFramer::Kind::binary) {
          const auto e = ndi::parse_bx(f.bytes, tr, static_cast<std::uint16_t>(option));
          (e == ndi::ParseError::ok ? t.bx_ok : t.bx_bad)++;
          if (e == ndi::ParseError::ok) t.handles += static_cast<int>(tr.count);
          continue;
        }
        const auto checked = ndi::check_reply_line({reinterpret_cast<const char*>(f.bytes.data()), f.bytes.size()});
        (checked.check == ndi::LineCheck::ok ? t.ascii_ok : t.ascii_bad)++;
        if (checked.check == ndi::LineCheck::ok && tracking && cmd[0] == 'T' &&
            ndi::classify(checked.payload).cls == ndi::ReplyClass::data) {
          const auto e = ndi::parse_tx(checked.payload, tr, static_cast<std::uint16_t>(option));
          (e == ndi::ParseError::ok ? t.tx_ok : t.tx_bad)++;
          if (e == ndi::ParseError::ok) t.handles += static_cast<int>(tr.count);
        }
      }
    }
    t.unterminated += framer.pending() > 0 ? 1 : 0;
  }
  return t;
}
}  // namespace

TEST(RecordedNdi, EveryReplyOfTheRealAuroraAndPolarisLogsVerifies) {
  REQUIRE_DATA();
  const char* files[] = {
      "aurora_stream_multichan_11_11_2005.txt", "aurora_stream_11_05_2005.txt",
      "aurora_stream_09_28_2005.txt",           "polaris_stream_08_31_2005_NDICommandInterpreter.txt",
      "polaris_stream_11_05_2005.txt",          "polaris_stream_09_29_2005.txt",
      "polaris_stream_07_27_2005.txt"};
  int total_tx = 0, total_bx = 0;
  for (const char* f : files) {
    auto cap = lapnav::io::read_serial_capture(kStreams / f, CaptureEncoding::escaped);
    ASSERT_TRUE(cap) << cap.error().message;
    EXPECT_TRUE(cap.value().length_mismatches.empty()) << f << ": " << cap.value().length_mismatches.front();
    const NdiTally t = decode_ndi_capture(cap.value());
    EXPECT_GT(t.ascii_ok, 5) << f;
    EXPECT_EQ(t.ascii_bad, 0) << f;
    EXPECT_EQ(t.tx_bad, 0) << f;
    EXPECT_EQ(t.bx_bad, 0) << f;
    EXPECT_EQ(t.unterminated, 0) << f;
    total_tx += t.tx_ok;
    total_bx += t.bx_ok;
  }
  EXPECT_GE(total_tx, 40);
  EXPECT_GE(total_bx, 100);  // the NDICommandInterpreter log holds 151 BX replies
}

TEST(RecordedNdi, TheDualFiveDofAuroraToolDecodesToUnitQuaternionsAndMillimetres) {
  REQUIRE_DATA();
  auto cap =
      lapnav::io::read_serial_capture(kStreams / "aurora_stream_multichan_11_11_2005.txt", CaptureEncoding::escaped);
  ASSERT_TRUE(cap);
  int valid = 0, missing = 0;
  for (const auto& ex : cap.value().exchanges) {
    if (as_text(ex.command).rfind("TX:", 0) != 0) continue;
    std::string line = as_text(ex.receives.front());
    line.pop_back();
    ndi::TrackingReply tr;
    ASSERT_EQ(ndi::parse_tx(ndi::check_reply_line(line).payload, tr), ndi::ParseError::ok);
    for (std::size_t i = 0; i < tr.count; ++i) {
      const auto& h = tr.handles[i];
      EXPECT_TRUE(h.handle == 0x0A || h.handle == 0x0B);
      if (h.state == ndi::HandleState::valid) {
        ++valid;
        const Eigen::Vector3d t(h.t_mm[0], h.t_mm[1], h.t_mm[2]);
        EXPECT_LT(t.norm(), 1000.0);  // inside an Aurora field generator's reach
        EXPECT_NEAR(Eigen::Quaterniond(h.q[0], h.q[1], h.q[2], h.q[3]).norm(), 1.0, 1e-12);
        EXPECT_EQ(h.q[3], 0.0);  // 5DOF: no roll, so the minimal rotation from z has qz = 0
      } else {
        ++missing;
      }
    }
  }
  EXPECT_GT(valid, 5);
  EXPECT_GT(missing, 0);
}

TEST(RecordedNdi, RawBinaryLogMatchesItsEscapedTwin) {
  REQUIRE_DATA();
  auto txt = lapnav::io::read_serial_capture(kStreams / "polaris_stream_08_31_2005_NDICommandInterpreter.txt",
                                             CaptureEncoding::escaped);
  auto bin = lapnav::io::read_serial_capture(kStreams / "polaris_stream_08_31_2005_NDICommandInterpreter.bin",
                                             CaptureEncoding::raw);
  ASSERT_TRUE(txt && bin);
  const NdiTally a = decode_ndi_capture(txt.value());
  const NdiTally b = decode_ndi_capture(bin.value());
  EXPECT_EQ(a.bx_ok, b.bx_ok);
  EXPECT_EQ(a.tx_ok, b.tx_ok);
  EXPECT_EQ(b.bx_bad + b.tx_bad + b.ascii_bad + b.unterminated, 0);
}

TEST(RecordedNdi, DeliberatelyCorruptedStressLogYieldsNoUnverifiedReply) {
  REQUIRE_DATA();
  auto stress = lapnav::io::read_serial_capture(kStreams / "polaris_stream_NDICommandInterpreterStress.txt",
                                                CaptureEncoding::escaped);
  ASSERT_TRUE(stress);
  const NdiTally t = decode_ndi_capture(stress.value());
  // Lines 64-67 of the log were damaged on purpose (garbage, a lost character, a lost LF, a
  // lost CR): each must be refused, never decoded into something.
  EXPECT_GE(t.ascii_bad + t.tx_bad + t.bx_bad + t.unterminated, 3);
  EXPECT_GT(t.ascii_ok, 50);
  EXPECT_GT(t.bx_ok + t.tx_ok, 100);
}

TEST(RecordedFlock, TwoBirdGroupModeRecordsDecodeConsistently) {
  REQUIRE_DATA();
  auto cap = lapnav::io::read_serial_capture(kStreams / "flockofbirds_stream_06_06_2006.txt", CaptureEncoding::escaped);
  ASSERT_TRUE(cap) << cap.error().message;
  const double fs = bird::full_scale_mm(false);              // EXAMINE 3 answered 0: 36 in
  std::map<int, bird::BirdRecord> from_matrix;               // POINT with POSITION/MATRIX, per bird
  std::map<int, std::vector<bird::BirdRecord>> from_angles;  // STREAM with POSITION/ANGLES
  for (const auto& ex : cap.value().exchanges) {
    const std::string cmd = as_text(ex.command);
    const bool point = cmd == "B", stream = cmd == "@";
    if (!point && !stream) continue;
    const bird::RecordLayout layout{point ? bird::RecordFormat::position_matrix : bird::RecordFormat::position_angles,
                                    true, true};  // BUTTON MODE and GROUP MODE were on
    for (const auto& chunk : ex.receives) {
      ASSERT_EQ(chunk.size(), layout.bytes());
      bird::BirdRecord r;
      ASSERT_EQ(bird::decode_record(chunk, layout, fs, r), bird::RecordError::ok);
      ASSERT_TRUE(r.address == 1 || r.address == 2);
      if (point)
        from_matrix[r.address] = r;
      else
        from_angles[r.address].push_back(r);
    }
  }
  ASSERT_EQ(from_matrix.size(), 2u);
  for (int b : {1, 2}) {
    const auto& series = from_angles[b];
    ASSERT_GE(series.size(), 5u);
    // The same bird a few tens of ms later, through the other record format: the two
    // decodings (and our matrix/angle conventions) must agree.
    const bird::BirdRecord& m = from_matrix[b];
    const bird::BirdRecord& a = series.front();
    EXPECT_LT((m.position_mm - a.position_mm).norm(), 10.0) << "bird " << b;
    EXPECT_LT(m.orientation.angularDistance(a.orientation), 5.0 * M_PI / 180) << "bird " << b;
  }
  // Bird 1 lay still: consecutive ~100 Hz records agree to a millimetre. Bird 2 swings from
  // z = -194 mm to z = +101 mm over the first records (the log changed its hemisphere just
  // before streaming), then settles; its settled records agree too.
  const auto& b1 = from_angles[1];
  for (std::size_t i = 1; i < b1.size(); ++i) EXPECT_LT((b1[i].position_mm - b1[i - 1].position_mm).norm(), 1.5);
  const auto& b2 = from_angles[2];
  for (std::size_t i = b2.size() - 4; i < b2.size(); ++i)
    EXPECT_LT((b2[i].position_mm - b2[i - 1].position_mm).norm(), 3.0);
}
