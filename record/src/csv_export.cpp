#include "lapnav/record/csv_export.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>

#include "lapnav/io/mcap.hpp"
#include "lapnav/io/pose_stream.hpp"
#include "lapnav/record/recording_info.hpp"
#include "lapnav/record/tracker_messages.hpp"
#include "lapnav/record/video_messages.hpp"

namespace lapnav::record {

namespace {

using File = std::unique_ptr<std::FILE, int (*)(std::FILE*)>;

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
      auto s = sample_from_message(c, m);
      if (!s) {
        status_ = s.error();
        return;
      }
      poses_.write(s.value());
      ++result_.samples;
    } else if (is_video_topic(c.topic)) {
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
