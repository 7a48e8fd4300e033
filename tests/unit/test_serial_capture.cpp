// The IGSTK capture reader on small files written here: escapes, chunked replies, length
// mismatches, and garbage.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "lapnav/io/serial_capture.hpp"

namespace fs = std::filesystem;
using lapnav::io::CaptureEncoding;

namespace {
fs::path write_file(const std::string& name, const std::string& text) {
  const fs::path p = fs::temp_directory_path() / (name + "-" + std::to_string(getpid()));
  std::ofstream(p, std::ios::binary) << text;
  return p;
}
}  // namespace

TEST(SerialCapture, DecodesEscapesAndJoinsChunks) {
  const auto p = write_file("cap-ok",
                            "1.0  :    (INFO) 0. receive[10] RESETBE6F\\x0D\n"
                            "1.1  :    (INFO) 1. command[12] BX:0001C26D\\x0D\n"
                            "1.2  :    (INFO) 1. receive[6] \\xC4\\xA5\\x05\\x00.C\n"
                            "1.3  :    (INFO) 1. receive[4] a\\\\b\\x00\n");
  auto cap = lapnav::io::read_serial_capture(p, CaptureEncoding::escaped);
  fs::remove(p);
  ASSERT_TRUE(cap) << cap.error().message;
  ASSERT_EQ(cap.value().exchanges.size(), 2u);
  EXPECT_TRUE(cap.value().exchanges[0].command.empty());  // spontaneous RESET
  EXPECT_EQ(cap.value().exchanges[1].receives.size(), 2u);
  const auto reply = cap.value().exchanges[1].reply();
  ASSERT_EQ(reply.size(), 10u);
  EXPECT_EQ(reply[0], 0xC4);
  EXPECT_EQ(reply[7], '\\');  // the logger writes a backslash twice
  EXPECT_TRUE(cap.value().length_mismatches.empty());
}

TEST(SerialCapture, ReportsEntriesWhoseLengthDisagrees) {
  const auto p = write_file("cap-short", "1.0 : (INFO) 3. receive[9] OKAYA89\\x0D\n");
  auto cap = lapnav::io::read_serial_capture(p, CaptureEncoding::escaped);
  fs::remove(p);
  ASSERT_TRUE(cap);
  ASSERT_EQ(cap.value().length_mismatches.size(), 1u);
  EXPECT_NE(cap.value().length_mismatches[0].find("entry 3 receive logs 9 bytes but holds 8"), std::string::npos);
}

TEST(SerialCapture, NegativeOrHugeLengthsAreNotEntries) {  // found by fuzz_text_inputs
  const auto p = write_file("cap-neg", "8. command[-8] xx\n9. command[99999999999999] yy\n3. receive[4] OKAY");
  auto cap = lapnav::io::read_serial_capture(p, CaptureEncoding::raw);
  fs::remove(p);
  ASSERT_TRUE(cap);
  ASSERT_EQ(cap.value().exchanges.size(), 1u);
  EXPECT_EQ(cap.value().exchanges[0].reply(), (std::vector<std::uint8_t>{'O', 'K', 'A', 'Y'}));
}

TEST(SerialCapture, RefusesFilesThatAreNotCaptures) {
  static constexpr char kBinary[] =
      "\x7f"
      "ELF\x02\x01\0\0 not a log ]] [[ 5. command[";
  const auto garbage = write_file("cap-garbage", std::string(kBinary, sizeof kBinary - 1));  // NULs included
  auto cap = lapnav::io::read_serial_capture(garbage, CaptureEncoding::raw);
  fs::remove(garbage);
  ASSERT_FALSE(cap);
  EXPECT_NE(cap.error().message.find("no 'N. command[len]'"), std::string::npos);
  auto missing = lapnav::io::read_serial_capture("/nonexistent/capture.txt", CaptureEncoding::escaped);
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("/nonexistent/capture.txt: cannot open"), std::string::npos);
}
