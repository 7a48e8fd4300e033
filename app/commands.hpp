#pragma once
// Subcommands of the lapnav executable. Each registers its options on the CLI11 app and
// returns the process exit code when run.
#include <CLI/CLI.hpp>
#include <functional>

namespace lapnav::app {

using Command = std::function<int()>;
Command add_track_command(CLI::App& app);
Command add_filter_command(CLI::App& app);
Command add_capture_command(CLI::App& app);
Command add_calibrate_command(CLI::App& app);
Command add_register_command(CLI::App& app);
Command add_volume_command(CLI::App& app);
Command add_run_command(CLI::App& app);
Command add_sim_tracker_command(CLI::App& sim);
Command add_sim_replay_command(CLI::App& sim);

// Set by SIGINT/SIGTERM: long-running commands finish cleanly.
bool stop_requested();
void install_stop_handlers();

}  // namespace lapnav::app
