// The `lapnav track` output format (docs/formats.md "Pose streams"): exact lines for each
// status, and what it writes read back.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "lapnav/io/pose_stream.hpp"

using lapnav::core::ToolSample;
using lapnav::core::ToolStatus;

namespace {
std::string render(lapnav::io::PoseStreamFormat format, const std::vector<ToolSample>& samples) {
  char* buf = nullptr;
  std::size_t len = 0;
  std::FILE* f = open_memstream(&buf, &len);
  lapnav::io::PoseStreamWriter w(f, format);
  w.write_header();
  for (const auto& s : samples) w.write(s);
  std::fclose(f);
  std::string out(buf, len);
  std::free(buf);
  return out;
}

ToolSample sample(ToolStatus status) {
  ToolSample s;
  s.t_sample_ns = 123456789012;
  s.device_frame = 42;
  s.set_tool_name("0A");
  s.status = status;
  s.has_position = s.has_orientation = s.has_pose();
  s.position_mm = {1.5, -2.25, -300.0};
  s.orientation = Eigen::Quaterniond(-0.5, 0.5, 0.5, -0.5);  // printed with w >= 0
  s.quality = 0.125;
  return s;
}
}  // namespace

TEST(PoseStream, CsvPrintsPosesOnlyWhereTheStatusCarriesOne) {
  ToolSample bird = sample(ToolStatus::ok);
  bird.set_tool_name("bird2");
  bird.quality.reset();
  bird.has_orientation = false;  // a POSITION-only record
  EXPECT_EQ(
      render(lapnav::io::PoseStreamFormat::csv, {sample(ToolStatus::ok), sample(ToolStatus::partial),
                                                 sample(ToolStatus::missing), sample(ToolStatus::out_of_volume), bird}),
      "t_ns,tool,status,x_mm,y_mm,z_mm,qw,qx,qy,qz,quality,frame\n"
      "123456789012,0A,ok,1.500,-2.250,-300.000,0.500000,-0.500000,-0.500000,0.500000,0.1250,42\n"
      "123456789012,0A,partial,1.500,-2.250,-300.000,0.500000,-0.500000,-0.500000,0.500000,0.1250,42\n"
      "123456789012,0A,missing,,,,,,,,0.1250,42\n"
      "123456789012,0A,out_of_volume,,,,,,,,0.1250,42\n"
      "123456789012,bird2,ok,1.500,-2.250,-300.000,,,,,,42\n");
}

TEST(PoseStream, JsonLinesUseNullForEmptyFields) {
  ToolSample s = sample(ToolStatus::missing);
  s.quality.reset();
  EXPECT_EQ(render(lapnav::io::PoseStreamFormat::jsonl, {s}),
            "{\"t_ns\":123456789012,\"tool\":\"0A\",\"status\":\"missing\",\"x_mm\":null,\"y_mm\":null,"
            "\"z_mm\":null,\"qw\":null,\"qx\":null,\"qy\":null,\"qz\":null,\"quality\":null,\"frame\":42}\n");
}

TEST(PoseStream, WhatTheWriterWritesReadsBackWithEitherLineEnd) {
  const std::vector<ToolSample> written{sample(ToolStatus::ok), sample(ToolStatus::missing),
                                        sample(ToolStatus::partial)};
  std::string text = render(lapnav::io::PoseStreamFormat::csv, written);
  std::string crlf;
  for (char c : text) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  const std::string path = ::testing::TempDir() + "pose_stream_test.csv";
  for (const std::string& bytes : {text, crlf}) {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
    auto stream = lapnav::io::open_pose_stream(path);
    ASSERT_TRUE(stream) << stream.error().message;
    for (const ToolSample& w : written) {
      ASSERT_TRUE(stream.value().next().value());
      auto r = lapnav::io::read_pose_stream_row(stream.value());
      ASSERT_TRUE(r) << r.error().message;
      EXPECT_EQ(r.value().status, w.status);
      EXPECT_EQ(r.value().t_sample_ns, w.t_sample_ns);
      EXPECT_EQ(r.value().device_frame, w.device_frame);
      EXPECT_EQ(r.value().has_pose(), w.has_pose());
      if (w.has_pose()) {
        EXPECT_LT((r.value().position_mm - w.position_mm).norm(), 1e-9);
        EXPECT_LT(r.value().orientation.angularDistance(w.orientation), 1e-6);  // sign-free
      }
    }
    EXPECT_FALSE(stream.value().next().value());
  }
  std::FILE* f = std::fopen(path.c_str(), "wb");
  std::fputs("t_ns,tool,status,x_mm,y_mm,z_mm,qw,qx,qy,qz,quality,frame\n1,0A,ok,1,2,3,2,0,0,0,,5\n", f);
  std::fclose(f);
  auto stream = lapnav::io::open_pose_stream(path);
  ASSERT_TRUE(stream && stream.value().next().value());
  EXPECT_EQ(lapnav::io::read_pose_stream_row(stream.value()).error().message,
            path + ":2: column 'qw': expected a unit quaternion (|q| = 2.000000), got '2'");
  std::remove(path.c_str());
}
