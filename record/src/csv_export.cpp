#include "lapnav/record/csv_export.hpp"

#include <sys/stat.h>

#include <nlohmann/json.hpp>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>

#include "lapnav/io/mcap.hpp"
#include "lapnav/io/pose_stream.hpp"
#include "lapnav/record/recording_info.hpp"
#include "lapnav/record/video_messages.hpp"

namespace lapnav::record {

namespace {

using File = std::unique_ptr<std::FILE, int (*)(std::FILE*)>;

// A /tracker/TOOL message (the pose stream's JSON line) back to the sample it was.
core::Result<core::ToolSample> sample_of(const io::McapChannel& c, const io::McapMessage& m) {
  const auto j = nlohmann::json::parse(m.data.begin(), m.data.end(), nullptr, false);
  const auto bad = [&] { return core::invalid(c.topic, "a sample that is not the pose stream's JSON line"); };
  if (!j.is_object() || !j.contains("status") || !j["status"].is_string() || !j.contains("tool")) return bad();
  core::ToolSample s;
  const auto status = core::tool_status_from_string(j["status"].get<std::string>());
  if (!status) return bad();
  s.status = *status;
  s.t_sample_ns = static_cast<std::int64_t>(m.log_time);
  s.t_receive_ns = static_cast<std::int64_t>(m.publish_time);
  s.device_frame = m.sequence;
  s.set_tool_name(j["tool"].get<std::string>());
  auto number = [&](const char* key, double& out) {
    if (!j.contains(key) || !j[key].is_number()) return false;
    out = j[key].get<double>();
    return true;
  };
  double v[7];
  s.has_position = number("x_mm", v[0]) && number("y_mm", v[1]) && number("z_mm", v[2]);
  s.has_orientation = number("qw", v[3]) && number("qx", v[4]) && number("qy", v[5]) && number("qz", v[6]);
  if (s.has_position) s.position_mm = {v[0], v[1], v[2]};
  if (s.has_orientation) s.orientation = Eigen::Quaterniond(v[3], v[4], v[5], v[6]);
  double q = 0;
  if (number("quality", q)) s.quality = q;
  return s;
}

class CsvVisitor final : public io::McapVisitor {
 public:
  CsvVisitor(std::FILE* tracker, std::FILE* frames) : poses_(tracker, io::PoseStreamFormat::csv), frames_(frames) {
    poses_.write_header();
    std::fprintf(frames_, "sequence,t_capture_ns,t_dequeued_ns,width,height,format\n");
  }
  void schema(const io::McapSchema& s) override { schemas_[s.id] = s.name; }
  void message(const io::McapChannel& c, const io::McapMessage& m) override {
    if (!status_) return;
    if (c.topic.starts_with(kTrackerTopicPrefix)) {
      auto s = sample_of(c, m);
      if (!s) {
        status_ = s.error();
        return;
      }
      poses_.write(s.value());
      ++result_.samples;
    } else if (c.topic == kImageTopic || c.topic == kCompressedImageTopic) {
      auto f = decode_video_message(schemas_[c.schema_id], c, m);
      if (!f) {
        status_ = f.error();
        return;
      }
      const auto& x = f.value();
      std::fprintf(frames_, "%u,%lld,%lld,%u,%u,%s\n", x.sequence, static_cast<long long>(x.t_capture_ns),
                   static_cast<long long>(x.t_dequeued_ns), x.width, x.height, camera::fourcc_name(x.fourcc).c_str());
      ++result_.frames;
    }
  }
  core::Status status_;
  CsvExport result_;

 private:
  io::PoseStreamWriter poses_;
  std::FILE* frames_;
  std::map<std::uint16_t, std::string> schemas_;
};

}  // namespace

core::Result<CsvExport> export_csv(const std::string& recording, const std::string& out_dir) {
  if (::mkdir(out_dir.c_str(), 0755) != 0)
    return core::invalid(out_dir, errno == EEXIST ? "the folder exists already; name a new one"
                                                  : std::string("cannot create the folder: ") + std::strerror(errno));
  File tracker(std::fopen((out_dir + "/tracker.csv").c_str(), "w"), &std::fclose);
  File frames(std::fopen((out_dir + "/frames.csv").c_str(), "w"), &std::fclose);
  if (!tracker || !frames) return core::invalid(out_dir, "cannot write tracker.csv and frames.csv there");
  CsvVisitor visitor(tracker.get(), frames.get());
  auto report = io::read_mcap(recording_file(recording), visitor);
  if (!report) return report.error();
  if (!visitor.status_) return visitor.status_.error();
  if (std::fflush(tracker.get()) != 0 || std::fflush(frames.get()) != 0)
    return core::invalid(out_dir, std::string("cannot write: ") + std::strerror(errno));
  return visitor.result_;
}

}  // namespace lapnav::record
