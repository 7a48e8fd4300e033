#include "lapnav/record/recording_info.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>

#include "lapnav/record/session_recorder.hpp"
#include "lapnav/record/video_messages.hpp"

namespace lapnav::record {

namespace {

class InfoVisitor final : public io::McapVisitor {
 public:
  explicit InfoVisitor(RecordingInfo& info) : info_(info) {}
  void schema(const io::McapSchema& s) override { schemas_[s.id] = s.name; }
  void message(const io::McapChannel& c, const io::McapMessage& m) override {
    auto& s = info_.streams[c.topic];
    const auto t = static_cast<std::int64_t>(m.log_time);
    if (s.count == 0) {
      s.schema = schemas_[c.schema_id];
      s.first_t_ns = s.last_t_ns = t;
    }
    s.first_t_ns = std::min(s.first_t_ns, t);
    s.last_t_ns = std::max(s.last_t_ns, t);
    ++s.count;
    if (is_video_topic(c.topic)) {
      ++info_.video_frames;
      if (has_sequence_ && m.sequence > last_sequence_ + 1) info_.video_gaps += m.sequence - last_sequence_ - 1;
      has_sequence_ = true;
      last_sequence_ = m.sequence;
    } else if (c.topic.starts_with(kTrackerTopicPrefix)) {
      ++info_.tracker_samples;
    } else if (c.topic == kRecorderTopic) {
      const auto j = nlohmann::json::parse(m.data.begin(), m.data.end(), nullptr, false);
      if (j.is_object() && j.contains("dropped") && j["dropped"].is_number_unsigned())
        info_.dropped = std::max(info_.dropped, j["dropped"].get<std::uint64_t>());
    }
  }
  void attachment(const io::McapAttachment& a) override { info_.attachments.push_back(a.name); }

 private:
  RecordingInfo& info_;
  std::map<std::uint16_t, std::string> schemas_;
  bool has_sequence_ = false;
  std::uint32_t last_sequence_ = 0;
};

}  // namespace

double RecordingInfo::duration_s() const {
  std::int64_t first = 0, last = 0;
  bool any = false;
  for (const auto& [topic, s] : streams) {
    first = any ? std::min(first, s.first_t_ns) : s.first_t_ns;
    last = any ? std::max(last, s.last_t_ns) : s.last_t_ns;
    any = true;
  }
  return static_cast<double>(last - first) * 1e-9;
}

std::string recording_file(const std::string& where) {
  std::error_code ec;
  if (std::filesystem::is_directory(where, ec)) return (std::filesystem::path(where) / kRecordingFile).string();
  return where;
}

core::Result<RecordingInfo> read_recording_info(const std::string& where) {
  RecordingInfo info;
  info.path = recording_file(where);
  InfoVisitor visitor(info);
  auto report = io::read_mcap(info.path, visitor);
  if (!report) return report.error();
  info.report = std::move(report.value());
  return info;
}

}  // namespace lapnav::record
