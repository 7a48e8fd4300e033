// NDI codec against the golden vectors of docs/protocols.md §3 (verbatim from sources, CRC
// computed, synthesized replies) and against every single-byte corruption of them.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "lapnav/emtracker/ndi_codec.hpp"

namespace ndi = lapnav::emtracker::ndi;

namespace {
std::vector<std::uint8_t> bytes_from_hex(std::string_view hex) {
  std::vector<std::uint8_t> out;
  for (std::size_t i = 0; i + 1 < hex.size();) {
    if (hex[i] == ' ') {
      ++i;
      continue;
    }
    std::uint32_t v = 0;
    ndi::parse_hex(hex.substr(i, 2), v);
    out.push_back(static_cast<std::uint8_t>(v));
    i += 2;
  }
  return out;
}
}  // namespace

TEST(NdiCrc, CheckValueOfCrc16Arc) { EXPECT_EQ(ndi::crc16("123456789"), 0xBB3D); }

TEST(NdiCrc, FastCrcEqualsTheBitwiseDefinitionAtEveryLengthAndSplit) {
  // docs/protocols.md §1.4, in words: XOR each byte into the low 8 bits, then 8 times shift
  // right, XOR 0xA001 when the bit shifted out was 1.
  auto bitwise = [](const std::vector<std::uint8_t>& v) {
    std::uint16_t crc = 0;
    for (std::uint8_t b : v) {
      crc ^= b;
      for (int i = 0; i < 8; ++i)
        crc = (crc & 1) ? static_cast<std::uint16_t>((crc >> 1) ^ 0xA001) : static_cast<std::uint16_t>(crc >> 1);
    }
    return crc;
  };
  std::mt19937 rng(1);
  for (std::size_t len = 0; len < 300; ++len) {
    std::vector<std::uint8_t> v(len);
    for (auto& b : v) b = static_cast<std::uint8_t>(rng());
    ASSERT_EQ(ndi::crc16(v), bitwise(v)) << "length " << len;
    const std::size_t cut = len / 3;  // a running CRC continued over a second part
    EXPECT_EQ(ndi::crc16(std::span(v).subspan(cut), ndi::crc16(std::span(v).first(cut))), bitwise(v));
  }
}

TEST(NdiCrc, VerbatimRepliesFromSourcesVerify) {  // docs/protocols.md §3.1
  for (const char* line : {"OKAYA896", "RESETBE6F", "WARNING7423", "D.001.00450D4", "1D4C1", "001414", "010A001C1B5",
                           "030A0010B0010C001C254", "040A0010B0010C0010D001ECFB", "040A01F0B01F0C01F0D01F2DDB",
                           "Testing!A81C", "Info.Timeout.PINIT=5\n96A7"}) {
    EXPECT_EQ(ndi::check_reply_line(line).check, ndi::LineCheck::ok) << line;
  }
  // The PSRCH example docs/protocols.md §3.1 says to discard: its CRC does not verify.
  EXPECT_EQ(ndi::check_reply_line("10B3876530000005B7FFF").check, ndi::LineCheck::bad_crc);
}

TEST(NdiCommand, BuildsCommandsWithCrc) {  // docs/protocols.md §3.1 and §3.2
  EXPECT_EQ(ndi::make_command("INIT"), "INIT:E3A5\r");
  EXPECT_EQ(ndi::make_command("VER", "0"), "VER:065EE\r");
  EXPECT_EQ(ndi::make_command("GETINFO", "Features.Firmware.Version"), "GETINFO:Features.Firmware.Version0492\r");
  const std::pair<const char*, const char*> computed[] = {{"TSTART:", "5423"},
                                                          {"TSTOP:", "2C14"},
                                                          {"TSTART:80", "1B0B"},
                                                          {"COMM:00000", "0084"},
                                                          {"COMM:50000", "0048"},
                                                          {"COMM:40000", "C075"},
                                                          {"COMM:A0000", "0BF8"},
                                                          {"BEEP:1", "8404"},
                                                          {"VER:4", "A6EF"},
                                                          {"TX:0001", "031A"},
                                                          {"TX:0801", "C19B"},
                                                          {"TX:1001", "FF1B"},
                                                          {"BX:0001", "C26D"},
                                                          {"BX:0801", "00EC"},
                                                          {"BX:1001", "3E6C"},
                                                          {"PHSR:00", "20FF"},
                                                          {"PHSR:01", "E03E"},
                                                          {"PHSR:02", "E17E"},
                                                          {"PHSR:03", "21BF"},
                                                          {"PINIT:01", "31EA"},
                                                          {"PENA:01D", "6D3B"},
                                                          {"PHINF:010001", "CFAC"},
                                                          {"PHRQ:*********1****", "A4C1"},
                                                          {"APIREV:", "443E"},
                                                          {"ERROR01", "6BC2"},
                                                          {"ERROR04", "6802"},
                                                          {"ERROR0C", "4E42"},
                                                          {"ERROR23", "CA42"},
                                                          {"0", "1400"}};
  for (auto [payload, crc] : computed) {
    EXPECT_EQ(ndi::make_reply(payload), std::string(payload) + crc + "\r") << payload;
  }
}

TEST(NdiClassify, RecognisesReplyClasses) {
  EXPECT_EQ(ndi::classify("OKAY").cls, ndi::ReplyClass::okay);
  EXPECT_EQ(ndi::classify("RESET").cls, ndi::ReplyClass::reset);
  EXPECT_EQ(ndi::classify("ERROR13").cls, ndi::ReplyClass::error);
  EXPECT_EQ(ndi::classify("ERROR13").code, 0x13);
  EXPECT_EQ(ndi::classify("WARNING").cls, ndi::ReplyClass::warning);
  EXPECT_EQ(ndi::classify("WARNING02").code, 2);
  EXPECT_EQ(ndi::classify("010A001").cls, ndi::ReplyClass::data);
  EXPECT_NE(ndi::error_meaning(0x13).find("SROM"), std::string_view::npos);
  EXPECT_NE(ndi::error_meaning(0x0D).find("no tool"), std::string_view::npos);
}

TEST(NdiTx, DecodesSynthesizedValidAndMissingReplies) {  // docs/protocols.md §3.3
  const std::string valid = "010A+10000+00000+00000+00000+001050-002025-015000+0125000000031000004D2\n0000F6E6";
  const auto line = ndi::check_reply_line(valid);
  ASSERT_EQ(line.check, ndi::LineCheck::ok);
  ndi::TrackingReply r;
  ASSERT_EQ(ndi::parse_tx(line.payload, r), ndi::ParseError::ok);
  ASSERT_EQ(r.count, 1u);
  const auto& h = r.handles[0];
  EXPECT_EQ(h.handle, 0x0A);
  EXPECT_EQ(h.state, ndi::HandleState::valid);
  EXPECT_DOUBLE_EQ(h.q[0], 1.0);
  EXPECT_NEAR(h.t_mm[0], 10.50, 1e-9);
  EXPECT_NEAR(h.t_mm[1], -20.25, 1e-9);
  EXPECT_NEAR(h.t_mm[2], -150.00, 1e-9);
  EXPECT_NEAR(h.rms, 0.125, 1e-9);
  EXPECT_EQ(h.port_status, 0x31u);
  EXPECT_EQ(h.frame, 1234u);
  EXPECT_EQ(ndi::encode_tx_payload(r), line.payload);

  const auto missing = ndi::check_reply_line("010AMISSING00000031000004D3\n0000E85D");
  ASSERT_EQ(missing.check, ndi::LineCheck::ok);
  ASSERT_EQ(ndi::parse_tx(missing.payload, r), ndi::ParseError::ok);
  EXPECT_EQ(r.handles[0].state, ndi::HandleState::missing);
  EXPECT_EQ(r.handles[0].frame, 1235u);
}

TEST(NdiTx, AcceptsDisabledWithOrWithoutTrailingFields) {  // firmware differs, docs/protocols.md §1.10 note
  ndi::TrackingReply r;
  EXPECT_EQ(ndi::parse_tx("010ADISABLED\n0000", r), ndi::ParseError::ok);
  EXPECT_EQ(r.handles[0].state, ndi::HandleState::disabled);
  EXPECT_FALSE(r.handles[0].has_port_status);
  EXPECT_EQ(ndi::parse_tx("010ADISABLED0000000100000007\n0000", r), ndi::ParseError::ok);
  EXPECT_TRUE(r.handles[0].has_port_status);
}

TEST(NdiTx, RejectsMalformedReplies) {
  ndi::TrackingReply r;
  EXPECT_EQ(ndi::parse_tx("", r), ndi::ParseError::bad_count);
  EXPECT_EQ(ndi::parse_tx("ZZ", r), ndi::ParseError::bad_count);
  EXPECT_EQ(ndi::parse_tx("110A", r), ndi::ParseError::bad_count);  // 17 handles
  // Quaternion (0.5, 0, 0, 0) is not a rotation: never a pose.
  EXPECT_EQ(ndi::parse_tx("010A+05000+00000+00000+00000+001050-002025-015000+0125000000031000004D2\n0000", r),
            ndi::ParseError::bad_quaternion);
  EXPECT_EQ(ndi::parse_tx("010A+10000+00000+00000+00000+001050-002025-015000+0125000000031000004D2"
                          "0000",
                          r),
            ndi::ParseError::missing_lf);
  EXPECT_EQ(ndi::parse_tx("010A+10000+00000+0000X+00000+001050-002025-015000+0125000000031000004D2\n0000", r),
            ndi::ParseError::bad_field);
  EXPECT_EQ(ndi::parse_tx("010AMISSING00000031000004D3\n0000FF", r), ndi::ParseError::trailing_bytes);
  EXPECT_EQ(ndi::parse_tx("010AMISSING0000\n0000", r), ndi::ParseError::truncated);
  EXPECT_EQ(ndi::parse_tx("010ASOMETHING\n0000", r), ndi::ParseError::bad_field);
}

TEST(NdiBx, DecodesSynthesizedReplies) {  // docs/protocols.md §3.4
  const auto valid = bytes_from_hex(
      "C4 A5 2D 00 30 43 01 0A 01 00 00 80 3F 00 00 00 00 00 00 00 00 00 00 00 00 00 00 28 41 00 00 A2 C1 "
      "00 00 16 C3 00 00 00 3E 31 00 00 00 D2 04 00 00 00 00 12 C8");
  EXPECT_EQ(ndi::bx_total_size(valid), valid.size());
  ndi::TrackingReply r;
  ASSERT_EQ(ndi::parse_bx(valid, r), ndi::ParseError::ok);
  ASSERT_EQ(r.count, 1u);
  EXPECT_EQ(r.handles[0].state, ndi::HandleState::valid);
  EXPECT_DOUBLE_EQ(r.handles[0].t_mm[0], 10.5);
  EXPECT_DOUBLE_EQ(r.handles[0].t_mm[1], -20.25);
  EXPECT_DOUBLE_EQ(r.handles[0].t_mm[2], -150.0);
  EXPECT_DOUBLE_EQ(r.handles[0].rms, 0.125);
  EXPECT_EQ(r.handles[0].frame, 1234u);
  EXPECT_EQ(ndi::encode_bx(r), valid);

  const auto missing = bytes_from_hex("C4 A5 0D 00 29 83 01 0A 02 31 00 00 00 D3 04 00 00 00 00 A2 78");
  ASSERT_EQ(ndi::parse_bx(missing, r), ndi::ParseError::ok);
  EXPECT_EQ(r.handles[0].state, ndi::HandleState::missing);
  EXPECT_EQ(r.handles[0].frame, 1235u);
  EXPECT_EQ(ndi::encode_bx(r), missing);

  const auto disabled = bytes_from_hex("C4 A5 05 00 2E 43 01 0A 04 00 00 7F D9");
  ASSERT_EQ(ndi::parse_bx(disabled, r), ndi::ParseError::ok);
  EXPECT_EQ(r.handles[0].state, ndi::HandleState::disabled);
  EXPECT_EQ(ndi::encode_bx(r), disabled);
}

TEST(NdiBx, FrameNumbersAboveTwoToThe31AreUnsigned) {  // the ndicapi sign bug, docs/protocols.md §4.1 item 4
  ndi::TrackingReply r;
  r.count = 1;
  r.handles[0] = {0x0A, ndi::HandleState::missing, false, {1, 0, 0, 0}, {0, 0, 0}, 0, true, 0x31, 4294967170u};
  ndi::TrackingReply back;
  ASSERT_EQ(ndi::parse_bx(ndi::encode_bx(r), back), ndi::ParseError::ok);
  EXPECT_EQ(back.handles[0].frame, 4294967170u);
}

TEST(NdiBx, EverySingleByteCorruptionIsRejected) {
  const auto valid = bytes_from_hex(
      "C4 A5 2D 00 30 43 01 0A 01 00 00 80 3F 00 00 00 00 00 00 00 00 00 00 00 00 00 00 28 41 00 00 A2 C1 "
      "00 00 16 C3 00 00 00 3E 31 00 00 00 D2 04 00 00 00 00 12 C8");
  std::mt19937 rng(7);
  ndi::TrackingReply r;
  for (std::size_t i = 0; i < valid.size(); ++i) {
    for (int trial = 0; trial < 8; ++trial) {
      auto bad = valid;
      bad[i] = static_cast<std::uint8_t>(bad[i] ^ (1 + rng() % 255));
      EXPECT_NE(ndi::parse_bx(bad, r), ndi::ParseError::ok) << "byte " << i;
    }
  }
  for (std::size_t n = 0; n < valid.size(); ++n)
    EXPECT_NE(ndi::parse_bx(std::span(valid).first(n), r), ndi::ParseError::ok) << "truncated to " << n;
}

TEST(NdiBx, RejectsNonFiniteFloatsEvenWithValidCrc) {
  ndi::TrackingReply r;
  r.count = 1;
  r.handles[0].state = ndi::HandleState::valid;
  r.handles[0].has_transform = true;
  r.handles[0].t_mm = {std::numeric_limits<double>::quiet_NaN(), 0, 0};
  ndi::TrackingReply back;
  EXPECT_EQ(ndi::parse_bx(ndi::encode_bx(r), back), ndi::ParseError::non_finite);
}

TEST(NdiTx, RoundTripsWithinTheWireQuantisation) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> pos(-600, 600), ang(-1, 1);
  for (int trial = 0; trial < 500; ++trial) {
    ndi::TrackingReply r;
    r.count = 1 + trial % 8;
    for (std::size_t i = 0; i < r.count; ++i) {
      auto& h = r.handles[i];
      h.handle = static_cast<std::uint8_t>(0x0A + i);
      h.state = ndi::HandleState::valid;
      h.has_transform = true;
      Eigen::Quaterniond q(ang(rng), ang(rng), ang(rng), ang(rng));
      q.normalize();
      h.q = {q.w(), q.x(), q.y(), q.z()};
      h.t_mm = {pos(rng), pos(rng), pos(rng)};
      h.rms = 0.3;
      h.port_status = 0x31;
      h.frame = static_cast<std::uint32_t>(trial);
    }
    ndi::TrackingReply back;
    ASSERT_EQ(ndi::parse_tx(ndi::encode_tx_payload(r), back), ndi::ParseError::ok);
    for (std::size_t i = 0; i < r.count; ++i) {
      for (int k = 0; k < 3; ++k) EXPECT_LE(std::abs(back.handles[i].t_mm[k] - r.handles[i].t_mm[k]), 0.005 + 1e-9);
      for (int k = 0; k < 4; ++k) EXPECT_LE(std::abs(back.handles[i].q[k] - r.handles[i].q[k]), 2e-4);
    }
  }
}

TEST(NdiPhsr, ParsesHandleLists) {
  std::vector<ndi::PhsrEntry> list;
  ASSERT_TRUE(ndi::parse_phsr("030A0010B0010C001", list));
  ASSERT_EQ(list.size(), 3u);
  EXPECT_EQ(list[2].handle, 0x0C);
  EXPECT_EQ(list[2].status, 0x001);
  ASSERT_TRUE(ndi::parse_phsr("00", list));
  EXPECT_TRUE(list.empty());
  EXPECT_FALSE(ndi::parse_phsr("020A001", list));  // count says 2, one entry present
  EXPECT_FALSE(ndi::parse_phsr("", list));
}
