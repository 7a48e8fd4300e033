#pragma once
// Subcommands of the lapnav executable. Each registers its options on the CLI11 app and
// returns the process exit code when run.
#include <CLI/CLI.hpp>

#include <functional>
#include <string_view>

#include "lapnav/hal/stop_signal.hpp"

namespace lapnav::appliance {}

namespace lapnav::app {

using Command = std::function<int()>;
Command add_track_command(CLI::App& app);
Command add_filter_command(CLI::App& app);
Command add_capture_command(CLI::App& app);
Command add_calibrate_command(CLI::App& app);
Command add_register_command(CLI::App& app);
Command add_volume_command(CLI::App& app);
Command add_run_command(CLI::App& app);
Command add_record_command(CLI::App& app);
Command add_sim_tracker_command(CLI::App& sim);
Command add_sim_replay_command(CLI::App& sim);

// A command's refusal: `lapnav COMMAND: sentence` on stderr, and the exit status 1.
int fail(std::string_view command, std::string_view sentence);

// The commands wire the appliance library's parts (docs/architecture.md "Layers").
using namespace appliance;  // NOLINT(google-build-using-namespace)
using hal::stop_requested;

}  // namespace lapnav::app
