#include "lapnav/appliance/plus_export.hpp"

#include <sys/mman.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>

#include "lapnav/appliance/filter_config.hpp"
#include "lapnav/appliance/run_recording.hpp"
#include "lapnav/camera/convert.hpp"
#include "lapnav/core/time/pose_history.hpp"
#include "lapnav/core/time/tool_tracking.hpp"
#include "lapnav/io/mcap.hpp"
#include "lapnav/record/recording_info.hpp"
#include "lapnav/record/tracker_messages.hpp"
#include "lapnav/record/video_messages.hpp"

namespace lapnav::appliance {

namespace {

bool is_video(const std::string& topic) {
  return topic == record::kImageTopic || topic == record::kCompressedImageTopic;
}

// What the header needs, read in a first pass: the samples in the order they were recorded, the
// frames without their pixels, when each drawn frame was drawn, and the small attachments.
class Collect final : public io::McapVisitor {
 public:
  void schema(const io::McapSchema& s) override { schemas[s.id] = s.name; }
  void message(const io::McapChannel& c, const io::McapMessage& m) override {
    if (!status) return;
    if (c.topic.starts_with(record::kTrackerTopicPrefix)) {
      auto s = record::sample_from_message(c, m);
      if (!s) return void(status = s.error());
      samples.push_back(s.value());
    } else if (is_video(c.topic)) {
      auto f = record::decode_video_message(schemas[c.schema_id], c, m);
      if (!f) return void(status = f.error());
      frames.push_back(f.value());
      frames.back().data = {};
    } else if (c.topic == kFrameLogTopic) {
      const auto j = nlohmann::json::parse(m.data.begin(), m.data.end(), nullptr, false);
      if (j.is_object() && j.value("video", false) && j["sequence"].is_number_unsigned())
        drawn[j["sequence"].get<std::uint32_t>()] = static_cast<std::int64_t>(m.log_time);
    }
  }
  void attachment(const io::McapAttachment& a) override { attachments[a.name].assign(a.data.begin(), a.data.end()); }

  std::map<std::uint16_t, std::string> schemas;
  std::vector<core::ToolSample> samples;
  std::vector<camera::Frame> frames;
  std::map<std::uint32_t, std::int64_t> drawn;
  std::map<std::string, std::string> attachments;
  core::Status status;
};

// The second pass: each frame's pixels as RGB, in the order of the first.
class WritePixels final : public io::McapVisitor {
 public:
  WritePixels(std::FILE* out, std::size_t rgb_bytes) : out_(out), rgb_(rgb_bytes) {}
  void schema(const io::McapSchema& s) override { schemas_[s.id] = s.name; }
  void message(const io::McapChannel& c, const io::McapMessage& m) override {
    if (!status || !is_video(c.topic)) return;
    auto f = record::decode_video_message(schemas_[c.schema_id], c, m);
    if (!f) return void(status = f.error());
    if (auto st = camera::convert_to_rgb(f.value(), rgb_); !st) return void(status = st);
    if (std::fwrite(rgb_.data(), 1, rgb_.size(), out_) != rgb_.size())
      status = core::invalid("the sequence file", std::string("cannot write: ") + std::strerror(errno));
    ++written;
  }
  core::Status status;
  std::uint64_t written = 0;

 private:
  std::FILE* out_;
  std::vector<std::uint8_t> rgb_;
  std::map<std::uint16_t, std::string> schemas_;
};

// The run's filter settings (its attached filter file, by session.json) and temporal offset.
core::Status settings_of(const Collect& c, FilterSettings& filters, std::int64_t& offset_ns) {
  const auto session = c.attachments.find("session.json");
  if (session == c.attachments.end()) return {};  // not a run's recording: the defaults, no offset
  const auto j = nlohmann::json::parse(session->second, nullptr, false);
  if (!j.is_object()) return core::invalid("session.json", "not JSON");
  offset_ns = j.value("time_offset_ns", std::int64_t{0});
  for (const auto& a : j.value("attached", nlohmann::json::array())) {
    if (a.value("role", "") != "tracker.filter" || !a.contains("identity") || a["identity"].empty()) continue;
    const std::string name = std::filesystem::path(a["identity"][0].value("file", "")).filename().string();
    const auto file = c.attachments.find(name);
    if (file == c.attachments.end()) return core::invalid(name, "named by session.json but not attached");
    // The filter file's reader takes a path: the attachment through a memory file.
    const int fd = memfd_create("filter.yaml", MFD_CLOEXEC);
    if (fd < 0 || write(fd, file->second.data(), file->second.size()) != static_cast<ssize_t>(file->second.size())) {
      if (fd >= 0) close(fd);
      return core::invalid(name, "cannot read the attached filter settings");
    }
    auto st = load_filter_config("/proc/self/fd/" + std::to_string(fd), filters);
    close(fd);
    if (!st) return st;
  }
  return {};
}

struct ToolTrack {
  explicit ToolTrack(const core::PoseFilterConfig& c) : filter(c), history(256, c.horizon_ns, c.smoothing_steps) {}
  core::PoseFilter filter;
  core::PoseHistory history;  // as the loop's (run_devices.hpp TrackedTool)
};

void write_matrix(std::FILE* out, const core::Pose& p) {
  const Eigen::Matrix3d r = p.rotation.toRotationMatrix();
  for (int i = 0; i < 3; ++i) std::fprintf(out, "%.9g %.9g %.9g %.9g ", r(i, 0), r(i, 1), r(i, 2), p.translation_mm[i]);
  std::fprintf(out, "0 0 0 1");
}

}  // namespace

std::string plus_tool_name(const std::string& tool) {
  if (tool.empty()) return "Tool";
  if (std::isdigit(static_cast<unsigned char>(tool[0]))) return "Tool" + tool;
  std::string s = tool;
  s[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(s[0])));
  return s;
}

core::Result<PlusExport> export_plus(const std::string& recording, const std::string& out_path) {
  const std::string file = record::recording_file(recording);
  Collect c;
  auto first = io::read_mcap(file, c);
  if (!first) return first.error();
  if (!c.status) return c.status.error();
  if (c.frames.empty()) return core::invalid(file, "no video frames: a PLUS sequence needs them");
  const std::uint32_t w = c.frames[0].width, h = c.frames[0].height;
  for (const auto& f : c.frames)
    if (f.width != w || f.height != h)
      return core::invalid(file, "frames of more than one size: " + std::to_string(w) + "x" + std::to_string(h) +
                                     " and " + std::to_string(f.width) + "x" + std::to_string(f.height));
  FilterSettings filters;
  std::int64_t offset_ns = 0;
  if (auto st = settings_of(c, filters, offset_ns); !st) return st.error();

  std::error_code ec;
  if (std::filesystem::exists(out_path, ec)) return core::invalid(out_path, "exists already; name a new file");
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> out(std::fopen(out_path.c_str(), "wb"), &std::fclose);
  if (!out) return core::invalid(out_path, std::string("cannot create: ") + std::strerror(errno));
  std::FILE* o = out.get();
  std::fprintf(o,
               "ObjectType = Image\nNDims = 3\nAnatomicalOrientation = RAI\nBinaryData = True\n"
               "BinaryDataByteOrderMSB = False\nCenterOfRotation = 0 0 0\nCompressedData = False\n"
               "DimSize = %u %u %zu\nKinds = domain domain list\nElementNumberOfChannels = 3\n"
               "ElementSpacing = 1 1 1\nElementType = MET_UCHAR\nOffset = 0 0 0\n"
               "TransformMatrix = 1 0 0 0 1 0 0 0 1\nUltrasoundImageOrientation = MF\n"
               "UltrasoundImageType = RGB_COLOR\n",
               w, h, c.frames.size());
  // Each frame's poses as the loop took them: the samples that had arrived when it was drawn
  // (or, for a frame not drawn, when the driver gave it), through each tool's filter.
  std::map<std::string, std::unique_ptr<ToolTrack>> tracks;
  std::vector<std::string> order;
  for (const auto& s : c.samples)
    if (!tracks.count(s.tool_name().data())) {
      order.emplace_back(s.tool_name());
      tracks.emplace(order.back(), std::make_unique<ToolTrack>(filters.for_tool(order.back())));
    }
  std::size_t next = 0;
  for (std::size_t i = 0; i < c.frames.size(); ++i) {
    const camera::Frame& f = c.frames[i];
    const auto d = c.drawn.find(f.sequence);
    const std::int64_t arrived_by = d != c.drawn.end() ? d->second : f.t_dequeued_ns;
    for (; next < c.samples.size() && c.samples[next].t_receive_ns <= arrived_by; ++next) {
      ToolTrack& t = *tracks.at(std::string(c.samples[next].tool_name()));
      core::record(t.history, core::filter_sample(t.filter, c.samples[next]));
    }
    for (const auto& tool : order) {
      const core::PoseAnswer a = tracks.at(tool)->history.at(f.t_capture_ns + offset_ns);
      const std::string name = plus_tool_name(tool);
      std::fprintf(o, "Seq_Frame%04zu_%sToTrackerTransform = ", i, name.c_str());
      write_matrix(o, a.ok() ? a.pose.T_field_sensor : core::Pose{});
      std::fprintf(o, "\nSeq_Frame%04zu_%sToTrackerTransformStatus = %s\n", i, name.c_str(), a.ok() ? "OK" : "INVALID");
    }
    std::fprintf(o,
                 "Seq_Frame%04zu_Timestamp = %.6f\nSeq_Frame%04zu_UnfilteredTimestamp = %.6f\n"
                 "Seq_Frame%04zu_FrameNumber = %u\nSeq_Frame%04zu_ImageStatus = OK\n",
                 i, static_cast<double>(f.t_capture_ns) * 1e-9, i, static_cast<double>(f.t_dequeued_ns) * 1e-9, i,
                 f.sequence, i);
  }
  std::fprintf(o, "ElementDataFile = LOCAL\n");
  WritePixels pixels(o, static_cast<std::size_t>(w) * h * 3);
  auto second = io::read_mcap(file, pixels);
  if (!second) return second.error();
  if (!pixels.status) return pixels.status.error();
  if (std::fflush(o) != 0) return core::invalid(out_path, std::string("cannot write: ") + std::strerror(errno));
  return PlusExport{pixels.written, order.size()};
}

}  // namespace lapnav::appliance
