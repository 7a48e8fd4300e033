// lapnav run: the unit's main job: a scene's devices, calibrations, volumes and layers,
// run in the real-time loop (run_loop.hpp, which writes the frame log as it goes) until --frames
// or --duration or a signal, then the summary, the metrics JSON and, for simulated scenes, the
// error against run time.
#include <spdlog/spdlog.h>

#include <ctime>
#include <filesystem>
#include <fstream>

#include "commands.hpp"
#include "lapnav/appliance/result_files.hpp"
#include "lapnav/appliance/run_loop.hpp"
#include "lapnav/appliance/run_report.hpp"
#include "lapnav/appliance/scene_assets.hpp"
#include "lapnav/appliance/scene_config.hpp"
#include "lapnav/appliance/session_replay.hpp"
#include "lapnav/sim/lockstep_clock.hpp"

namespace lapnav::app {
namespace {

struct RunCommandOptions {
  std::string scene;
  bool window = false;
  bool headless = true;  // the default; the flag says so on a command line
  std::optional<long> frames;
  std::optional<double> duration_s;
  int snapshot_every = 0;
  std::string out_dir;
  std::string metrics;
  std::string record;
  bool lockstep = false;
  std::string replay;
  bool fast = false;
  std::optional<int> igtl_port;
};

// The run as its options gave it, for the recording.
std::string describe(const RunCommandOptions& o, const std::string& record) {
  std::string s = "lapnav run --scene " + o.scene + (o.window ? " --window" : "") + (o.lockstep ? " --lockstep" : "");
  if (!o.replay.empty()) s += " --replay " + o.replay + (o.fast ? " --fast" : "");
  if (o.frames) s += " --frames " + std::to_string(*o.frames);
  if (o.duration_s) s += " --duration " + std::to_string(*o.duration_s);
  return s + " --record " + record;
}

constexpr std::string_view kCommand = "run";

int run_run(const RunCommandOptions& o) {
  auto scene = load_scene(o.scene);
  if (!scene) return fail(kCommand, scene.error().message);
  if (o.snapshot_every > 0 && o.out_dir.empty()) return fail(kCommand, "--snapshot-every needs --out DIR");
  if (!o.out_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(o.out_dir, ec);
    if (ec) return fail(kCommand, "--out " + o.out_dir + ": cannot create the folder (" + ec.message() + ")");
    if (auto why = unwritable((std::filesystem::path(o.out_dir) / "frames.csv").string()))
      return fail(kCommand, "--out " + *why);
  }
  if (!o.metrics.empty())
    if (auto why = unwritable(o.metrics)) return fail(kCommand, "--metrics " + *why);
  std::string record = o.record;
  if (record.empty() && !scene.value().record_folder.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(scene.value().record_folder, ec);
    if (ec)
      return fail(kCommand,
                  "record: " + scene.value().record_folder + ": cannot create the folder (" + ec.message() + ")");
    const std::time_t now = std::time(nullptr);
    char name[32];
    std::strftime(name, sizeof name, "%Y-%m-%dT%H-%M-%SZ", std::gmtime(&now));
    record = (std::filesystem::path(scene.value().record_folder) / name).string();
  }
  const sim::LockstepClock lockstep_clock;  // before the replay, whose threads run on it
  std::unique_ptr<SessionReplay> replay;
  if (!o.replay.empty()) {
    auto opened = SessionReplay::open(o.replay, scene.value());
    if (!opened) return fail(kCommand, opened.error().message);
    replay = std::move(opened.value());
  }
  const bool lockstep = o.lockstep || o.fast;
  if (lockstep)
    if (auto s = check_lockstep(scene.value(), replay != nullptr); !s)
      return fail(kCommand, std::string(o.fast ? "--fast: " : "--lockstep: ") + s.error().message);
  const hal::Clock& clock = lockstep ? static_cast<const hal::Clock&>(lockstep_clock) : hal::monotonic_clock();
  // A replay shows as many screens as the recording did, unless told otherwise.
  std::optional<long> frames = o.frames;
  if (replay && !frames && !o.duration_s) frames = static_cast<long>(replay->recorded_screens());
  RunOptions run_options{frames, o.duration_s, o.window, o.snapshot_every,    o.out_dir,    stop_requested,
                         {},     &clock,       record,   describe(o, record), replay.get(), o.igtl_port};
  // Before the GL context starts the driver's threads: with glibc's per-thread arenas the
  // resident heap creeps over a long run; one arena grown in large steps holds it flat.
  if (scene.value().lock_memory) hal::reserve_heap(16u << 20, 32u << 20, run_options.realtime);
  auto context = o.window ? render::EglContext::create_x11_window(scene.value().width, scene.value().height,
                                                                  "lapnav: " + scene.value().name)
                          : render::EglContext::create_headless();
  if (!context) return fail(kCommand, context.error().message);
  auto assets = build_scene_assets(scene.value(), clock.now_ns());
  if (!assets) return fail(kCommand, assets.error().message);
  auto run = run_scene(scene.value(), assets.value(), *context.value(), run_options);
  if (!run) return fail(kCommand, run.error().message);
  const nlohmann::json metrics = run_metrics(scene.value(), run.value());
  print_run_summary(scene.value(), run.value(), metrics);
  if (!o.metrics.empty()) {
    std::ofstream(o.metrics) << metrics.dump(2) << "\n";
    std::printf("wrote %s\n", o.metrics.c_str());
  }
  if (const RunResult& r = run.value(); r.igtl_port) {
    const igtl::ServerCounters& c = r.igtl;
    std::printf(
        "OpenIGTLink on port %d: %llu clients (%llu refused, %llu dropped for what they sent, %llu stalled), %llu "
        "messages sent, %llu lost to full queues\n",
        *r.igtl_port, static_cast<unsigned long long>(c.accepted), static_cast<unsigned long long>(c.refused),
        static_cast<unsigned long long>(c.dropped), static_cast<unsigned long long>(c.stalled),
        static_cast<unsigned long long>(c.sent), static_cast<unsigned long long>(c.lost));
  }
  if (replay) {
    std::printf("replayed %s: %llu screens (it holds %zu), from its %zu frames\n", replay->recording().c_str(),
                static_cast<unsigned long long>(run.value().frames), replay->recorded_screens(),
                replay->recorded_frames());
    if (const std::string why = replay->tracker_diverged(run.value().ended_ns); !why.empty())
      spdlog::warn("the replay's tracker stopped answering: {}", why);
    if (replay->frames_missing() > 0)
      spdlog::warn("{} frames were not in the recording when the replay needed them", replay->frames_missing());
  }
  if (!record.empty()) {
    std::printf("recorded %llu messages into %s/session.mcap (%llu dropped)\n",
                static_cast<unsigned long long>(run.value().recorded), record.c_str(),
                static_cast<unsigned long long>(run.value().record_dropped));
    if (!run.value().record_error.empty()) return fail(kCommand, run.value().record_error);
  }
  if (!o.out_dir.empty()) {
    const std::string csv = (std::filesystem::path(o.out_dir) / "frames.csv").string();
    std::printf("wrote %s\n", csv.c_str());
    if (!run.value().captured.empty()) {
      const std::string poses = (std::filesystem::path(o.out_dir) / "captured_poses.csv").string();
      if (auto s = write_captured_csv(poses, run.value()); !s) return fail(kCommand, s.error().message);
      std::printf("wrote %s\n", poses.c_str());
    }
    if (!run.value().frame_log_error.empty()) return fail(kCommand, run.value().frame_log_error);
    if (scene.value().world) {
      const std::string png = (std::filesystem::path(o.out_dir) / "errors.png").string();
      if (auto s = write_error_plot(png, csv, run.value()); !s) return fail(kCommand, s.error().message);
      std::printf("wrote %s\n", png.c_str());
    }
  }
  return 0;
}

}  // namespace

Command add_run_command(CLI::App& app) {
  auto o = std::make_shared<RunCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "run", "the navigation unit's main job: a scene's tracking, video and overlay in the real-time loop");
  cmd->add_option("--scene", o->scene, "scene file (config/scenes/*.yaml)")->required()->check(CLI::ExistingFile);
  auto* headless = cmd->add_flag("--headless", o->headless, "draw offscreen only (the default)");
  cmd->add_flag("--window", o->window, "show the overlay in an X11 window on $DISPLAY")->excludes(headless);
  auto* frames = cmd->add_option("--frames", o->frames, "stop after N screens")->check(CLI::PositiveNumber);
  cmd->add_option("--duration", o->duration_s, "stop after S seconds")->check(CLI::PositiveNumber)->excludes(frames);
  cmd->add_option("--snapshot-every", o->snapshot_every, "write every N-th screen as a PNG into --out")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--out", o->out_dir,
                  "folder for snapshots, frames.csv (one row per screen) and, for simulated scenes, errors.png");
  cmd->add_option("--metrics", o->metrics, "write the run's metrics as JSON");
  cmd->add_option("--record", o->record,
                  "record the session (video, tracker bytes and samples, frame log, events) into this new folder");
  auto* replay = cmd->add_option("--replay", o->replay,
                                 "play a session recording's tracker bytes and video frames into the unit's drivers "
                                 "in place of the scene's devices, at recorded timing");
  cmd->add_flag("--fast", o->fast, "with --replay: as fast as the machine draws, on the lockstep clock")->needs(replay);
  cmd->add_option("--igtl-port", o->igtl_port,
                  "serve OpenIGTLink (poses, state, video) on this TCP port, on the scene's openigtlink address "
                  "(127.0.0.1 unless it says otherwise)")
      ->check(CLI::Range(1, 65535));
  cmd->add_flag("--lockstep", o->lockstep,
                "run on a lockstep clock (simulated devices only): time passes only while every thread waits, "
                "so the run's timing is the same on any machine");
  return [o] { return run_run(*o); };  // SIGINT/SIGTERM end the run cleanly, its reports still written
}

}  // namespace lapnav::app
