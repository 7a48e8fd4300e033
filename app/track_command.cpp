// lapnav track: stream tracker samples to stdout (docs/formats.md "Pose streams").
#include <spdlog/spdlog.h>

#include <memory>
#include <optional>

#include "commands.hpp"
#include "lapnav/appliance/tracker_link.hpp"
#include "lapnav/emtracker/link_supervisor.hpp"
#include "lapnav/io/pose_stream.hpp"

namespace lapnav::app {
namespace {

struct TrackOptions {
  std::string tracker;  // empty: the sim: protocol, else aurora
  std::string port;
  std::optional<int> baud;
  std::optional<long> frames;
  std::optional<double> duration_s;
  std::string format = "csv";
  std::string config;
  std::optional<int> birds;
};

constexpr std::string_view kCommand = "track";

int run_track(const TrackOptions& o) {
  auto link =
      open_tracker_link({.tracker = o.tracker, .port = o.port, .baud = o.baud, .config = o.config, .birds = o.birds});
  if (!link) return fail(kCommand, link.error().message);
  emtracker::Tracker* tracker = link.value().tracker.get();
  emtracker::PollSchedule schedule = link.value().schedule;
  const hal::Clock& clock = hal::monotonic_clock();
  emtracker::LinkSupervisor sup(*tracker, clock);
  if (auto s = sup.connect(); !s) {
    print_link_counters(tracker->counters());
    return fail(kCommand, s.error().message);
  }
  io::PoseStreamWriter out(stdout, o.format == "csv" ? io::PoseStreamFormat::csv : io::PoseStreamFormat::jsonl);
  out.write_header();
  std::array<core::ToolSample, emtracker::kMaxToolsPerFrame> buf;
  const std::int64_t start = clock.now_ns();
  const std::int64_t end = o.duration_s ? start + static_cast<std::int64_t>(*o.duration_s * hal::kNsPerS) : INT64_MAX;
  long frames = 0;
  while (!stop_requested() && clock.now_ns() < end && (!o.frames || frames < *o.frames)) {
    const std::int64_t polled = clock.now_ns();
    const std::size_t n = sup.poll(buf);
    for (std::size_t i = 0; i < n; ++i) out.write(buf[i]);
    if (n > 0) {
      ++frames;
      std::fflush(stdout);
    }
    clock.sleep_until_ns(std::min(schedule.after_poll(polled, sup.repeated_frame(), clock.now_ns()), end));
  }
  const bool lost = sup.state() == emtracker::LinkSupervisor::State::reconnecting;
  sup.shutdown();
  print_link_counters(tracker->counters());
  if (lost)
    return fail(kCommand, "the run ended with the link down: " + sup.last_error().value_or(core::Error{}).message);
  return 0;
}

}  // namespace

Command add_track_command(CLI::App& app) {
  auto o = std::make_shared<TrackOptions>();
  CLI::App* cmd = app.add_subcommand("track", "stream tracker samples to stdout (CSV or JSON lines)");
  cmd->add_option("--tracker", o->tracker, "aurora or minibird (default: the sim: protocol, else aurora)")
      ->check(CLI::IsMember({"aurora", "minibird"}));
  cmd->add_option("--port", o->port,
                  "a path, auto (find the USB-serial adapter), serial:PATH?baud=N, pty:PATH, or "
                  "sim:aurora|minibird?tools=N&seed=S&faults=SPEC (an emulator in this process)")
      ->required();
  cmd->add_option("--baud", o->baud, "line rate (Aurora: negotiated with COMM; bird: its DIP switches)")
      ->check([](const std::string& v) {
        try {
          return hal::is_supported_baud(std::stoi(v)) ? std::string{} : "unsupported baud rate " + v;
        } catch (...) {
          return "not a baud rate: " + v;
        }
      });
  auto* frames =
      cmd->add_option("--frames", o->frames, "stop after N replies that carried samples (one line per tool each)")
          ->check(CLI::PositiveNumber);
  cmd->add_option("--duration", o->duration_s, "stop after S seconds")->check(CLI::PositiveNumber)->excludes(frames);
  cmd->add_option("--format", o->format, "csv or jsonl")->check(CLI::IsMember({"csv", "jsonl"}));
  cmd->add_option("--config", o->config, "device file (config/trackers/*.yaml)")->check(CLI::ExistingFile);
  cmd->add_option("--birds", o->birds, "minibird: number of birds on the FBB")->check(CLI::Range(1, 14));
  return [o] { return run_track(*o); };
}

}  // namespace lapnav::app
