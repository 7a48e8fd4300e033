// lapnav: the navigation unit's one executable. Wiring only (docs/architecture.md "Layers").
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <opencv2/core/utils/logger.hpp>

#include "commands.hpp"
#include "lapnav/hal/stop_signal.hpp"

int main(int argc, char** argv) {
  // Logs go to stderr: stdout carries data (poses, the emulator's port path).
  spdlog::set_default_logger(spdlog::stderr_color_mt("lapnav"));
  spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  // OpenCV's own log lines ("Can't open file ...") would repeat what lapnav's one sentence says.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  CLI::App app{"lapnav: EM-tracked laparoscopic navigation unit"};
  app.require_subcommand(1);
  app.fallthrough();  // --log-level may follow the subcommand too
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  auto track = lapnav::app::add_track_command(app);
  auto filter = lapnav::app::add_filter_command(app);
  auto capture = lapnav::app::add_capture_command(app);
  auto calibrate = lapnav::app::add_calibrate_command(app);
  auto register_ = lapnav::app::add_register_command(app);
  auto volume = lapnav::app::add_volume_command(app);
  auto run = lapnav::app::add_run_command(app);
  auto record = lapnav::app::add_record_command(app);
  CLI::App* sim = app.add_subcommand("sim", "simulated devices");
  sim->require_subcommand(1);
  auto sim_tracker = lapnav::app::add_sim_tracker_command(*sim);
  auto sim_replay = lapnav::app::add_sim_replay_command(*sim);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  spdlog::set_level(spdlog::level::from_str(log_level));
  lapnav::hal::install_stop_handlers();
  if (app.got_subcommand("track")) return track();
  if (app.got_subcommand("filter")) return filter();
  if (app.got_subcommand("capture")) return capture();
  if (app.got_subcommand("calibrate")) return calibrate();
  if (app.got_subcommand("register")) return register_();
  if (app.got_subcommand("volume")) return volume();
  if (app.got_subcommand("run")) return run();
  if (app.got_subcommand("record")) return record();
  return sim->got_subcommand("replay") ? sim_replay() : sim_tracker();
}
