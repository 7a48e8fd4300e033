// lapnav track: stream tracker samples to stdout (docs/formats.md "Pose streams").
#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include <memory>
#include <optional>

#include "commands.hpp"
#include "lapnav/appliance/run_igtl.hpp"
#include "lapnav/appliance/tracker_link.hpp"
#include "lapnav/emtracker/link_supervisor.hpp"
#include "lapnav/io/pose_stream.hpp"
#include "lapnav/record/software_version.hpp"
#include "lapnav/record/tracker_messages.hpp"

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
  std::string record;
  std::optional<int> igtl_port;
};

constexpr std::string_view kCommand = "track";

std::string track_config_json(const TrackOptions& o) {
  nlohmann::json j{{"command", "track"},
                   {"tracker", o.tracker},
                   {"port", o.port},
                   {"config", o.config},
                   {"software", record::software_version()}};
  if (o.baud) j["baud"] = *o.baud;
  if (o.birds) j["birds"] = *o.birds;
  return j.dump();
}

// The recording of a track: the options, the device file, then the port's bytes and the samples.
core::Result<std::unique_ptr<record::SessionRecorder>> start_recording(const TrackOptions& o) {
  auto r = record::SessionRecorder::start(o.record, {}, record::software_version());
  if (!r) return r.error();
  const auto t = hal::monotonic_clock().now_ns();
  const std::string config = track_config_json(o);
  r.value()->attach("track.json", "application/json", t,
                    std::span(reinterpret_cast<const std::uint8_t*>(config.data()), config.size()));
  if (!o.config.empty()) {
    if (auto st = record::attach_file(*r.value(), o.config, "application/yaml", t); !st) return st.error();
  }
  return r;
}

int run_track(const TrackOptions& o) {
  std::unique_ptr<record::SessionRecorder> recorder;
  if (!o.record.empty()) {
    auto r = start_recording(o);
    if (!r) return fail(kCommand, r.error().message);
    recorder = std::move(r.value());
  }
  auto link = open_tracker_link({.tracker = o.tracker,
                                 .port = o.port,
                                 .baud = o.baud,
                                 .config = o.config,
                                 .birds = o.birds,
                                 .recorder = recorder.get()});
  if (!link) return fail(kCommand, link.error().message);
  std::optional<record::TrackerRecording> recording;
  if (recorder) recording.emplace(*recorder);
  emtracker::Tracker* tracker = link.value().tracker.get();
  emtracker::PollSchedule schedule = link.value().schedule;
  const hal::Clock& clock = hal::monotonic_clock();
  emtracker::LinkSupervisor sup(*tracker, clock);
  if (auto s = sup.connect(); !s) {
    print_link_counters(tracker->counters());
    return fail(kCommand, s.error().message);
  }
  std::unique_ptr<igtl::Server> igtl_server;
  std::optional<IgtlSampleFeed> igtl;
  if (o.igtl_port) {
    auto started = igtl::Server::start({.port = *o.igtl_port}, clock);
    if (!started) return fail(kCommand, started.error().message);
    igtl_server = std::move(started.value());
    igtl.emplace(*igtl_server);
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
    for (std::size_t i = 0; i < n; ++i) {
      out.write(buf[i]);
      if (recording) recording->sample(buf[i]);
      if (igtl) igtl->sample(buf[i]);
    }
    if (igtl) igtl->link(sup.state() == emtracker::LinkSupervisor::State::tracking, clock.now_ns());
    if (n > 0) {
      ++frames;
      std::fflush(stdout);
    }
    clock.sleep_until_ns(std::min(schedule.after_poll(polled, sup.repeated_frame(), clock.now_ns()), end));
  }
  const bool lost = sup.state() == emtracker::LinkSupervisor::State::reconnecting;
  sup.shutdown();
  print_link_counters(tracker->counters());
  int status = 0;
  if (recorder) {
    const auto st = recorder->stop();
    const auto c = recorder->counters();
    std::fprintf(stderr, "recorded=%llu record_dropped=%llu\n", static_cast<unsigned long long>(c.messages),
                 static_cast<unsigned long long>(c.dropped));
    if (!st) status = fail(kCommand, st.error().message);
  }
  if (lost)
    return fail(kCommand, "the run ended with the link down: " + sup.last_error().value_or(core::Error{}).message);
  return status;
}

}  // namespace

Command add_track_command(CLI::App& app) {
  auto o = std::make_shared<TrackOptions>();
  CLI::App* cmd = app.add_subcommand("track", "stream tracker samples to stdout (CSV or JSON lines)");
  cmd->add_option("--tracker", o->tracker, "aurora or minibird (default: the sim: protocol, else aurora)")
      ->check(CLI::IsMember({"aurora", "minibird"}));
  cmd->add_option("--port", o->port,
                  "a path, auto (find the USB-serial adapter), serial:PATH?baud=N, pty:PATH, or "
                  "sim:aurora|minibird?tools=N&seed=S&faults=SPEC (an emulator in this process), or "
                  "igtl://HOST:PORT?transform=NAME,... (an OpenIGTLink server's transforms)")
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
  cmd->add_option("--record", o->record, "record the port's bytes and the samples to this new folder");
  cmd->add_option("--igtl-port", o->igtl_port,
                  "serve the samples over OpenIGTLink on 127.0.0.1 at this port, as TRANSFORM <tool>ToTracker")
      ->check(CLI::Range(1, 65535));
  return [o] { return run_track(*o); };
}

}  // namespace lapnav::app
