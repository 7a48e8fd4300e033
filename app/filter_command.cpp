// lapnav filter: the pose filter over a recorded pose stream (the CSV `lapnav track` writes),
// offline. Each tool gets its own filter and pose history; every input row gives one output
// row (or, with --at-times, every requested time one row per tool). Nothing is dropped
// without a count: refused samples come out as status "rejected", and the counts per tool go
// to stderr.
#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "lapnav/appliance/filter_config.hpp"
#include "lapnav/core/time/pose_history.hpp"
#include "lapnav/core/time/tool_tracking.hpp"
#include "lapnav/io/pose_stream.hpp"

namespace lapnav::app {
namespace {

struct FilterOptions {
  std::string in, out, config, at_times, model;
  bool skip_bad = false;
};

constexpr std::string_view kCommand = "filter";

struct ToolTrack {
  ToolTrack(const core::PoseFilterConfig& c) : filter(c), history(512, c.horizon_ns, c.smoothing_steps) {}
  core::PoseFilter filter;
  core::PoseHistory history;
  std::size_t next_query = 0;
  std::uint32_t previous_frame = 0;
};

struct Answer {
  std::int64_t t_ns;
  std::size_t tool_order;
  core::ToolSample row;
};

// A filtered pose as a pose-stream row.
core::ToolSample row_from(const core::FilteredPose& p, const core::ToolSample& like) {
  core::ToolSample r = like;
  r.t_sample_ns = p.t_ns;
  r.has_position = p.has_position;
  r.has_orientation = p.has_orientation;
  r.position_mm = p.T_field_sensor.translation_mm;
  r.orientation = p.T_field_sensor.rotation;
  if (p.flags & core::kPoseRejected) {
    r.status = core::ToolStatus::rejected;
  } else if (p.flags & core::kPosePartial) {
    r.status = core::ToolStatus::partial;
  } else {
    r.status = core::ToolStatus::ok;
  }
  return r;
}

core::ToolSample answer_row(const core::PoseAnswer& a, std::int64_t t, const std::string& tool, std::uint32_t frame) {
  core::ToolSample like;
  like.set_tool_name(tool);
  like.device_frame = frame;
  if (!a.ok()) {
    like.t_sample_ns = t;
    like.status = core::ToolStatus::missing;
    return like;
  }
  return row_from(a.pose, like);
}

core::Result<std::vector<std::int64_t>> read_times(const std::string& path) {
  auto times =
      io::read_csv_rows<std::int64_t>(path, {"t_ns"}, [](const io::CsvReader& row) -> core::Result<std::int64_t> {
        auto t = row.integer(0);
        if (!t) return row.error(0, "expected integer nanoseconds", true);
        return t.value();
      });
  if (times) std::sort(times.value().begin(), times.value().end());
  return times;
}

int run_filter(const FilterOptions& o) {
  FilterSettings settings;
  if (!o.config.empty())
    if (auto st = load_filter_config(o.config, settings); !st) return fail(kCommand, st.error().message);
  if (!o.model.empty()) {
    const auto model =
        o.model == "cv" ? core::MotionModel::constant_velocity : core::MotionModel::constant_acceleration;
    settings.defaults.model = model;
    for (auto& [name, c] : settings.tools) c.model = model;
  }
  std::vector<std::int64_t> times;
  if (!o.at_times.empty()) {
    auto t = read_times(o.at_times);
    if (!t) return fail(kCommand, t.error().message);
    times = std::move(t.value());
  }
  auto opened = io::open_pose_stream(o.in);
  if (!opened) return fail(kCommand, opened.error().message);
  io::CsvReader& in = opened.value();
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> out(std::fopen(o.out.c_str(), "w"), &std::fclose);
  if (!out) return fail(kCommand, "cannot write " + o.out);
  io::PoseStreamWriter writer(out.get(), io::PoseStreamFormat::csv);
  writer.write_header();

  std::map<std::string, ToolTrack> tracks;
  std::vector<std::string> tool_order;
  std::vector<Answer> answers;
  std::size_t skipped = 0;
  std::string first_skipped;
  while (true) {
    auto more = in.next();
    if (more && !more.value()) break;
    auto parsed = more ? io::read_pose_stream_row(in) : core::Result<core::ToolSample>(more.error());
    if (!parsed) {
      if (!o.skip_bad) return fail(kCommand, parsed.error().message + " (--skip-bad skips and counts such rows)");
      if (skipped++ == 0) first_skipped = parsed.error().message;
      continue;
    }
    const core::ToolSample& s = parsed.value();
    const std::string tool(s.tool_name());
    auto it = tracks.find(tool);
    if (it == tracks.end()) {
      it = tracks.emplace(tool, ToolTrack(settings.for_tool(tool))).first;
      tool_order.push_back(tool);
    }
    ToolTrack& track = it->second;
    const core::TrackingUpdate update = core::filter_sample(track.filter, s);
    (void)core::record(track.history, update);
    core::ToolSample row = s;
    if (update.has_state) {
      row = row_from(update.state, s);
    } else if (update.outcome != core::UpdateOutcome::no_pose) {  // out of order, duplicate, invalid
      row.status = core::ToolStatus::rejected;
      row.has_position = row.has_orientation = false;
    }
    if (times.empty()) {
      writer.write(row);
      continue;
    }
    // Times this tool's stream has now passed: the history holds states on both sides.
    const auto order =
        static_cast<std::size_t>(std::find(tool_order.begin(), tool_order.end(), tool) - tool_order.begin());
    for (; track.next_query < times.size() && times[track.next_query] < s.t_sample_ns; ++track.next_query) {
      const std::int64_t t = times[track.next_query];
      answers.push_back({t, order, answer_row(track.history.at(t), t, tool, track.previous_frame)});
    }
    track.previous_frame = s.device_frame;
  }
  for (std::size_t order = 0; order < tool_order.size(); ++order) {
    ToolTrack& track = tracks.at(tool_order[order]);
    for (; track.next_query < times.size(); ++track.next_query) {
      const std::int64_t t = times[track.next_query];
      answers.push_back({t, order, answer_row(track.history.at(t), t, tool_order[order], track.previous_frame)});
    }
  }
  std::stable_sort(answers.begin(), answers.end(), [](const Answer& a, const Answer& b) {
    return a.t_ns != b.t_ns ? a.t_ns < b.t_ns : a.tool_order < b.tool_order;
  });
  for (const Answer& a : answers) writer.write(a.row);

  for (const std::string& tool : tool_order) {
    const auto& c = tracks.at(tool).filter.counters();
    std::fprintf(
        stderr,
        "lapnav filter: %s: %llu accepted, %llu started (%llu after a gap, %llu re-acquisitions: %llu confirmed, %llu "
        "refuted), %llu gated, "
        "%llu out of order, %llu duplicate, %llu invalid, %llu without a pose\n",
        tool.c_str(), static_cast<unsigned long long>(c.accepted), static_cast<unsigned long long>(c.initialised),
        static_cast<unsigned long long>(c.reinit_after_gap), static_cast<unsigned long long>(c.reinit_after_rejections),
        static_cast<unsigned long long>(c.reacquisitions_confirmed),
        static_cast<unsigned long long>(c.reacquisitions_refuted), static_cast<unsigned long long>(c.rejected_gate),
        static_cast<unsigned long long>(c.out_of_order), static_cast<unsigned long long>(c.duplicate),
        static_cast<unsigned long long>(c.invalid), static_cast<unsigned long long>(c.no_pose));
    const core::PoseFilter& f = tracks.at(tool).filter;
    std::fprintf(stderr, "lapnav filter: %s: %s\n", tool.c_str(), core::describe(f.noise(), f.config()).c_str());
  }
  if (skipped > 0)
    std::fprintf(stderr, "lapnav filter: skipped %zu malformed rows; the first: %s\n", skipped, first_skipped.c_str());
  return 0;
}

}  // namespace

Command add_filter_command(CLI::App& app) {
  auto o = std::make_shared<FilterOptions>();
  CLI::App* cmd = app.add_subcommand("filter", "filter a recorded pose stream (lapnav track's CSV)");
  cmd->add_option("--in", o->in, "pose stream CSV to read")->required();
  cmd->add_option("--out", o->out, "filtered pose stream CSV to write")->required();
  cmd->add_option("--model", o->model, "motion model: cv (constant velocity) or ca (constant acceleration)")
      ->check(CLI::IsMember({"cv", "ca"}));
  cmd->add_option("--config", o->config, "filter settings YAML (config/filter.yaml)");
  cmd->add_option("--at-times", o->at_times, "CSV of t_ns: write each tool's pose at these times instead");
  cmd->add_flag("--skip-bad", o->skip_bad, "skip and count malformed rows instead of stopping at the first");
  return [o] { return run_filter(*o); };
}

}  // namespace lapnav::app
