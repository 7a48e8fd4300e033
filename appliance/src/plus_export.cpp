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
    } else if (record::is_video_topic(c.topic)) {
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
    if (!status || !record::is_video_topic(c.topic)) return;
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

using FrameFields = std::vector<std::vector<std::pair<std::string, std::string>>>;

// A pose as PLUS writes a transform: the 4x4 matrix row by row, millimetres.
std::string matrix_text(const core::Pose& p) {
  const Eigen::Matrix3d r = p.rotation.toRotationMatrix();
  std::string s;
  char v[32];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) std::snprintf(v, sizeof v, "%.9g ", r(i, j)), s += v;
    std::snprintf(v, sizeof v, "%.9g ", p.translation_mm[i]);
    s += v;
  }
  return s + "0 0 0 1";
}

// PLUS's MetaImage sequence (its .igs.mha files): the fields, each frame's Seq_FrameNNNN_ fields,
// then ElementDataFile = LOCAL and the pixels.
void write_metaimage_header(std::FILE* o, std::uint32_t w, std::uint32_t h, const FrameFields& fields) {
  std::fprintf(o,
               "ObjectType = Image\nNDims = 3\nAnatomicalOrientation = RAI\nBinaryData = True\n"
               "BinaryDataByteOrderMSB = False\nCenterOfRotation = 0 0 0\nCompressedData = False\n"
               "DimSize = %u %u %zu\nKinds = domain domain list\nElementNumberOfChannels = 3\n"
               "ElementSpacing = 1 1 1\nElementType = MET_UCHAR\nOffset = 0 0 0\n"
               "TransformMatrix = 1 0 0 0 1 0 0 0 1\nUltrasoundImageOrientation = MF\n"
               "UltrasoundImageType = RGB_COLOR\n",
               w, h, fields.size());
  for (std::size_t i = 0; i < fields.size(); ++i) {
    for (const auto& [k, v] : fields[i]) std::fprintf(o, "Seq_Frame%04zu_%s = %s\n", i, k.c_str(), v.c_str());
    std::fprintf(o, "Seq_Frame%04zu_ImageStatus = OK\n", i);
  }
  std::fprintf(o, "ElementDataFile = LOCAL\n");
}

// PLUS's NRRD sequence (its .seq.nrrd files): the colour axis first, then the frame's two, then
// the list; the frames' fields as key:=value pairs; a blank line, then the pixels.
void write_nrrd_header(std::FILE* o, std::uint32_t w, std::uint32_t h, const FrameFields& fields) {
  std::fprintf(
      o,
      "NRRD0004\n# Complete NRRD file format specification at:\n# http://teem.sourceforge.net/nrrd/format.html\n"
      "dimension: 4\nencoding: raw\nendian: little\nsizes: 3 %u %u %zu\ntype: unsigned char\n"
      "space dimension: 2\nspace directions: none (1,0) (0,1) none\nspace origin: (0,0)\n"
      "kinds: vector domain domain list\nultrasound image orientation:=MF\n"
      "ultrasound image type:=RGB_COLOR\n",
      w, h, fields.size());
  for (std::size_t i = 0; i < fields.size(); ++i) {
    for (const auto& [k, v] : fields[i]) std::fprintf(o, "Seq_Frame%04zu_%s:=%s\n", i, k.c_str(), v.c_str());
    std::fprintf(o, "Seq_Frame%04zu_ImageStatus:=OK\n", i);
  }
  std::fprintf(o, "\n");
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

  // Each frame's fields: its poses as the loop took them (from the samples that had arrived
  // when it was drawn, or, for a frame not drawn, when the driver gave it), its times and number.
  std::map<std::string, std::unique_ptr<ToolTrack>> tracks;
  std::vector<std::string> order;
  for (const auto& s : c.samples)
    if (!tracks.count(s.tool_name().data())) {
      order.emplace_back(s.tool_name());
      tracks.emplace(order.back(), std::make_unique<ToolTrack>(filters.for_tool(order.back())));
    }
  std::vector<std::vector<std::pair<std::string, std::string>>> fields(c.frames.size());
  std::size_t next = 0;
  char number[64];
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
      const std::string name = plus_tool_name(tool) + "ToTrackerTransform";
      fields[i].emplace_back(name, matrix_text(a.ok() ? a.pose.T_field_sensor : core::Pose{}));
      fields[i].emplace_back(name + "Status", a.ok() ? "OK" : "INVALID");
    }
    std::snprintf(number, sizeof number, "%.6f", static_cast<double>(f.t_capture_ns) * 1e-9);
    fields[i].emplace_back("Timestamp", number);
    std::snprintf(number, sizeof number, "%.6f", static_cast<double>(f.t_dequeued_ns) * 1e-9);
    fields[i].emplace_back("UnfilteredTimestamp", number);
    fields[i].emplace_back("FrameNumber", std::to_string(f.sequence));
  }

  std::error_code ec;
  if (std::filesystem::exists(out_path, ec)) return core::invalid(out_path, "exists already; name a new file");
  const bool nrrd = out_path.ends_with(".nrrd");
  if (!nrrd && !out_path.ends_with(".mha"))
    return core::invalid(out_path, "a PLUS sequence file is .igs.mha (MetaImage) or .seq.nrrd (NRRD)");
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> out(std::fopen(out_path.c_str(), "wb"), &std::fclose);
  if (!out) return core::invalid(out_path, std::string("cannot create: ") + std::strerror(errno));
  std::FILE* o = out.get();
  if (nrrd) {
    write_nrrd_header(o, w, h, fields);
  } else {
    write_metaimage_header(o, w, h, fields);
  }
  WritePixels pixels(o, static_cast<std::size_t>(w) * h * 3);
  auto second = io::read_mcap(file, pixels);
  if (!second) return second.error();
  if (!pixels.status) return pixels.status.error();
  if (std::fflush(o) != 0) return core::invalid(out_path, std::string("cannot write: ") + std::strerror(errno));
  return PlusExport{pixels.written, order.size()};
}

}  // namespace lapnav::appliance
