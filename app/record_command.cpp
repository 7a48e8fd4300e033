// lapnav record: what a session recording holds (info), whether it is whole (check), and its
// streams as the CSV files the other commands write (export) (docs/recording.md "Commands").
#include <nlohmann/json.hpp>

#include <cstdio>
#include <memory>
#include <string>

#include "commands.hpp"
#include "lapnav/appliance/plus_export.hpp"
#include "lapnav/record/csv_export.hpp"
#include "lapnav/record/recording_info.hpp"

namespace lapnav::app {
namespace {

constexpr std::string_view kCommand = "record";

nlohmann::json info_json(const record::RecordingInfo& info) {
  nlohmann::json streams = nlohmann::json::object();
  for (const auto& [topic, s] : info.streams)
    streams[topic] = {
        {"count", s.count}, {"first_t_ns", s.first_t_ns}, {"last_t_ns", s.last_t_ns}, {"schema", s.schema}};
  nlohmann::json damage = nlohmann::json::array();
  for (const auto& d : info.report.damage)
    damage.push_back({{"offset", d.offset}, {"length", d.length}, {"what", d.what}});
  return {{"file", info.path},
          {"file_bytes", info.report.file_bytes},
          {"whole", info.report.whole()},
          {"duration_s", info.duration_s()},
          {"streams", streams},
          {"video_frames", info.video_frames},
          {"video_gaps", info.video_gaps},
          {"tracker_samples", info.tracker_samples},
          {"dropped", info.dropped},
          {"attachments", info.attachments},
          {"damaged_bytes", info.report.damaged_bytes},
          {"damage", damage}};
}

void print_info(const record::RecordingInfo& info) {
  std::printf("%s: %llu bytes, %.3f s, %s\n", info.path.c_str(),
              static_cast<unsigned long long>(info.report.file_bytes), info.duration_s(),
              info.report.whole() ? "whole" : "not whole");
  for (const auto& [topic, s] : info.streams) {
    const double span = static_cast<double>(s.last_t_ns - s.first_t_ns) * 1e-9;
    const double rate = s.count > 1 && span > 0 ? static_cast<double>(s.count - 1) / span : 0.0;
    std::printf("  %-28s %8llu messages  %8.2f /s  %s\n", topic.c_str(), static_cast<unsigned long long>(s.count), rate,
                s.schema.c_str());
  }
  std::printf("video_frames=%llu video_gaps=%llu tracker_samples=%llu dropped=%llu damaged_bytes=%llu\n",
              static_cast<unsigned long long>(info.video_frames), static_cast<unsigned long long>(info.video_gaps),
              static_cast<unsigned long long>(info.tracker_samples), static_cast<unsigned long long>(info.dropped),
              static_cast<unsigned long long>(info.report.damaged_bytes));
  for (const auto& a : info.attachments) std::printf("  attachment %s\n", a.c_str());
  for (const auto& d : info.report.damage) std::printf("  damage: %s\n", d.what.c_str());
}

int run_info(const std::string& dir, bool json) {
  auto info = record::read_recording_info(dir);
  if (!info) return fail(kCommand, info.error().message);
  if (json) {
    std::printf("%s\n", info_json(info.value()).dump(2).c_str());
  } else {
    print_info(info.value());
  }
  return 0;
}

// Exit status 0 only for a whole file: every CRC matches, and it was closed.
int run_check(const std::string& dir) {
  auto info = record::read_recording_info(dir);
  if (!info) return fail(kCommand, info.error().message);
  const auto& r = info.value().report;
  if (r.whole()) {
    std::printf("%s: whole: %llu chunks, %llu messages, %llu attachments, every CRC matches\n",
                info.value().path.c_str(), static_cast<unsigned long long>(r.chunks),
                static_cast<unsigned long long>(r.messages), static_cast<unsigned long long>(r.attachments));
    return 0;
  }
  for (const auto& d : r.damage)
    std::fprintf(stderr, "lapnav record: %s: %s\n", info.value().path.c_str(), d.what.c_str());
  if (r.damage.empty()) std::fprintf(stderr, "lapnav record: %s: not closed\n", info.value().path.c_str());
  std::fprintf(stderr,
               "lapnav record: %s: not whole: %llu damaged bytes; %llu messages before and after the damage read\n",
               info.value().path.c_str(), static_cast<unsigned long long>(r.damaged_bytes),
               static_cast<unsigned long long>(r.messages));
  return 1;
}

int run_export(const std::string& dir, const std::string& csv, const std::string& plus) {
  if (csv.empty() && plus.empty())
    return fail(kCommand, "export: name what to write, --csv DIR or --plus FILE.igs.mha");
  if (!plus.empty()) {
    auto done = export_plus(dir, plus);
    if (!done) return fail(kCommand, done.error().message);
    std::printf("wrote %s (%llu frames, %llu tools)\n", plus.c_str(),
                static_cast<unsigned long long>(done.value().frames),
                static_cast<unsigned long long>(done.value().tools));
    if (csv.empty()) return 0;
  }
  auto done = record::export_csv(dir, csv);
  if (!done) return fail(kCommand, done.error().message);
  std::printf("wrote %s/tracker.csv (%llu samples) and %s/frames.csv (%llu frames)\n", csv.c_str(),
              static_cast<unsigned long long>(done.value().samples), csv.c_str(),
              static_cast<unsigned long long>(done.value().frames));
  return 0;
}

}  // namespace

Command add_record_command(CLI::App& app) {
  struct Options {
    std::string dir, csv, plus;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("record", "session recordings: what one holds, whether it is whole");
  cmd->require_subcommand(1);
  CLI::App* info = cmd->add_subcommand("info", "streams, counts, rates, gaps, drops and damage of a recording");
  info->add_option("DIR", o->dir, "the recording's folder (or its session.mcap)")->required();
  info->add_flag("--json", o->json, "as JSON");
  CLI::App* check = cmd->add_subcommand("check", "verify every CRC; exit status 0 only when the file is whole");
  check->add_option("DIR", o->dir, "the recording's folder (or its session.mcap)")->required();
  CLI::App* exp = cmd->add_subcommand("export", "a recording's streams as CSV files");
  exp->add_option("DIR", o->dir, "the recording's folder (or its session.mcap)")->required();
  exp->add_option("--csv", o->csv, "a new folder for tracker.csv (the pose stream) and frames.csv");
  exp->add_option("--plus", o->plus, "a new PLUS sequence file (.igs.mha): frames and poses for 3D Slicer");
  return [o, info, check] {
    if (info->parsed()) return run_info(o->dir, o->json);
    return check->parsed() ? run_check(o->dir) : run_export(o->dir, o->csv, o->plus);
  };
}

}  // namespace lapnav::app
