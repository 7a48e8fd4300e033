// The PLUS export of a recording: read back by our PLUS reader and by ITK's MetaIO and NrrdIO, frame
// count, timestamps, frame numbers and pixels as recorded, each tool's transform the filter's
// pose at the frame's capture time (a tool held still, so the truth is its pose), INVALID
// before the tool was seen; and the header laid out as PLUS's own files are.
#include <NrrdIO.h>
#include <gtest/gtest.h>
#include <linux/videodev2.h>
#include <metaImage.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>

#include "lapnav/appliance/plus_export.hpp"
#include "lapnav/camera/convert.hpp"
#include "lapnav/io/plus_sequence.hpp"
#include "lapnav/record/session_recorder.hpp"
#include "lapnav/record/tracker_messages.hpp"
#include "lapnav/record/video_messages.hpp"

namespace lapnav::appliance {
namespace {

namespace fs = std::filesystem;

constexpr std::uint32_t kW = 32, kH = 24;
constexpr std::int64_t kFramePeriod = 40'000'000, kSamplePeriod = 25'000'000;

// Frame k's YUYV bytes: a ramp that differs from frame to frame.
std::vector<std::uint8_t> yuyv(std::uint32_t k) {
  std::vector<std::uint8_t> b(kW * kH * 2);
  for (std::size_t i = 0; i < b.size(); ++i)
    b[i] = static_cast<std::uint8_t>(i % 2 ? 128 : (16 + (i / 2 + 7 * k) % 200));
  return b;
}

class PlusExportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("test_plus_export_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(PlusExportTest, FramesAndTheFiltersPosesReadBackByOurReaderAndItks) {
  core::Pose held;
  held.translation_mm = Eigen::Vector3d(12.5, -40.25, -210.0);
  held.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  {
    auto r = record::SessionRecorder::start((dir_ / "rec").string(), {}, "test");
    ASSERT_TRUE(r);
    auto& rec = *r.value();
    const auto video = record::video_channel(
        rec,
        {.fourcc = V4L2_PIX_FMT_YUYV, .width = kW, .height = kH, .bytesperline = 2 * kW, .sizeimage = kW * kH * 2});
    record::TrackerRecording tracker(rec);
    // The tool is first seen at 0.3 s; frames every 40 ms from 0.1 s, samples every 25 ms.
    std::int64_t t_sample = 300'000'000;
    for (std::uint32_t k = 0; k < 20; ++k) {
      const std::int64_t t = 100'000'000 + k * kFramePeriod;
      for (; t_sample <= t; t_sample += kSamplePeriod) {
        core::ToolSample s;
        s.set_tool_name("0A");
        s.status = core::ToolStatus::ok;
        s.has_position = s.has_orientation = true;
        s.position_mm = held.translation_mm;
        s.orientation = held.rotation;
        s.t_sample_ns = t_sample;
        s.t_receive_ns = t_sample + 2'000'000;
        s.device_frame = static_cast<std::uint32_t>(t_sample / kSamplePeriod);
        tracker.sample(s);
      }
      const auto bytes = yuyv(k);
      camera::Frame f{.t_capture_ns = t, .t_dequeued_ns = t + 30'000'000, .sequence = 100 + k};
      f.fourcc = V4L2_PIX_FMT_YUYV, f.width = kW, f.height = kH, f.bytesperline = 2 * kW, f.data = bytes;
      ASSERT_TRUE(record::record_frame(rec, video, f));
    }
    ASSERT_TRUE(rec.stop());
  }
  const std::string out = (dir_ / "seq.igs.mha").string();
  auto done = export_plus((dir_ / "rec").string(), out);
  ASSERT_TRUE(done) << done.error().message;
  EXPECT_EQ(done.value().frames, 20u);

  auto seq = io::read_plus_sequence(out);
  ASSERT_TRUE(seq) << seq.error().message;
  ASSERT_EQ(seq.value().frames.size(), 20u);
  for (std::uint32_t k = 0; k < 20; ++k) {
    const io::PlusFrame& f = seq.value().frames[k];
    const std::int64_t t = 100'000'000 + k * kFramePeriod;
    EXPECT_EQ(f.frame_number, 100 + k);
    EXPECT_NEAR(*f.timestamp_s, static_cast<double>(t) * 1e-9, 1e-6);
    EXPECT_NEAR(*f.unfiltered_timestamp_s, static_cast<double>(t + 30'000'000) * 1e-9, 1e-6);
    const io::PlusTransform& x = f.transforms.at("Tool0AToTracker");
    // Seen by the time the frame was given (its dequeue time): from 0.3 s on.
    EXPECT_EQ(x.valid, t + 30'000'000 >= 302'000'000 + kSamplePeriod) << k;
    if (!x.valid) continue;
    EXPECT_LT((x.pose.translation_mm - held.translation_mm).norm(), 1e-6) << k;
    EXPECT_LT(x.pose.rotation.angularDistance(held.rotation), 2e-6) << k;  // the samples keep 6 decimals
  }

  // ITK's MetaIO: the image's size, its three channels of bytes, and each frame's RGB pixels.
  MetaImage image;
  ASSERT_TRUE(image.Read(out.c_str(), true));
  EXPECT_EQ(image.NDims(), 3);
  EXPECT_EQ(image.DimSize(0), static_cast<int>(kW));
  EXPECT_EQ(image.DimSize(1), static_cast<int>(kH));
  EXPECT_EQ(image.DimSize(2), 20);
  EXPECT_EQ(image.ElementNumberOfChannels(), 3);
  EXPECT_EQ(image.ElementType(), MET_UCHAR);
  const auto* pixels = static_cast<const std::uint8_t*>(image.ElementData());
  std::vector<std::uint8_t> rgb(kW * kH * 3);
  for (std::uint32_t k = 0; k < 20; ++k) {
    const auto bytes = yuyv(k);
    camera::Frame f;
    f.fourcc = V4L2_PIX_FMT_YUYV, f.width = kW, f.height = kH, f.bytesperline = 2 * kW, f.data = bytes;
    ASSERT_TRUE(camera::convert_to_rgb(f, rgb));
    EXPECT_TRUE(std::equal(rgb.begin(), rgb.end(), pixels + k * rgb.size())) << "frame " << k;
  }

  // The header as PLUS writes its own: these fields in this order, then the frames' fields,
  // then the data.
  std::ifstream in(out);
  std::vector<std::string> keys;
  for (std::string line; std::getline(in, line) && !line.starts_with("Seq_");)
    keys.push_back(line.substr(0, line.find(" = ")));
  const std::vector<std::string> plus{"ObjectType",
                                      "NDims",
                                      "AnatomicalOrientation",
                                      "BinaryData",
                                      "BinaryDataByteOrderMSB",
                                      "CenterOfRotation",
                                      "CompressedData",
                                      "DimSize",
                                      "Kinds",
                                      "ElementNumberOfChannels",
                                      "ElementSpacing",
                                      "ElementType",
                                      "Offset",
                                      "TransformMatrix",
                                      "UltrasoundImageOrientation",
                                      "UltrasoundImageType"};
  EXPECT_EQ(keys, plus);

  // The same as NRRD, read by ITK's NrrdIO: its axes, each frame's fields, and the pixels.
  const std::string nrrd = (dir_ / "seq.seq.nrrd").string();
  ASSERT_TRUE(export_plus((dir_ / "rec").string(), nrrd));
  std::unique_ptr<Nrrd, decltype(&nrrdNuke)> n(nrrdNew(), &nrrdNuke);
  ASSERT_EQ(nrrdLoad(n.get(), nrrd.c_str(), nullptr), 0);
  ASSERT_EQ(n->dim, 4u);
  EXPECT_EQ(n->type, nrrdTypeUChar);
  const std::size_t sizes[4] = {3, kW, kH, 20};
  for (unsigned a = 0; a < 4; ++a) EXPECT_EQ(n->axis[a].size, sizes[a]);
  EXPECT_EQ(n->axis[0].kind, nrrdKindVector);
  EXPECT_EQ(n->axis[3].kind, nrrdKindList);
  EXPECT_TRUE(std::equal(pixels, pixels + kW * kH * 3 * 20, static_cast<const std::uint8_t*>(n->data)));
  std::unique_ptr<char, decltype(&std::free)> frame_number(nrrdKeyValueGet(n.get(), "Seq_Frame0007_FrameNumber"),
                                                           &std::free);
  ASSERT_TRUE(frame_number);
  EXPECT_STREQ(frame_number.get(), "107");
  std::unique_ptr<char, decltype(&std::free)> status(
      nrrdKeyValueGet(n.get(), "Seq_Frame0019_Tool0AToTrackerTransformStatus"), &std::free);
  ASSERT_TRUE(status);
  EXPECT_STREQ(status.get(), "OK");

  EXPECT_FALSE(export_plus((dir_ / "rec").string(), out));  // an existing file is not written over
  EXPECT_FALSE(export_plus((dir_ / "rec").string(), (dir_ / "seq.txt").string()));
  EXPECT_EQ(plus_tool_name("0A"), "Tool0A");
  EXPECT_EQ(plus_tool_name("bird2"), "Bird2");
}

}  // namespace
}  // namespace lapnav::appliance
