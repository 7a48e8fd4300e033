#pragma once
// SIGINT and SIGTERM as a request to stop: long-running commands and loops poll it and finish
// cleanly (files closed, the device left at its defaults) instead of dying mid-write.
namespace lapnav::hal {

void install_stop_handlers();
bool stop_requested();

}  // namespace lapnav::hal
