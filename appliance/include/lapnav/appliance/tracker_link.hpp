#pragma once
// A tracker as a command line or a scene names it (device_uri.hpp): the emulator when it is
// sim:, the serial port, and the driver of its protocol, ready for a LinkSupervisor to connect.
#include <memory>
#include <optional>
#include <string>

#include "lapnav/appliance/simulated_tracker.hpp"
#include "lapnav/emtracker/poll_schedule.hpp"
#include "lapnav/emtracker/tracker.hpp"
#include "lapnav/hal/posix_serial_port.hpp"
#include "lapnav/record/recording_serial_port.hpp"

namespace lapnav::appliance {

struct TrackerLinkOptions {
  std::string tracker;  // aurora or minibird; empty: the sim: protocol, else aurora
  std::string port;     // a path, auto, serial:, pty: or sim: (device_uri.hpp)
  std::optional<int> baud;
  std::string config;  // a device file (config/trackers/*.yaml), or empty
  std::optional<int> birds;
  ToolMotion motion;  // a simulated world's motion for a sim: tracker
  std::optional<sim::JitterModel> jitter;
  const hal::Clock* clock = &hal::monotonic_clock();  // the driver's, the port's and a sim: tracker's
  record::SessionRecorder* recorder = nullptr;        // records the port's bytes when given
};

struct TrackerLink {
  std::unique_ptr<SimulatedTracker> simulated;  // before the port, so that it outlives it
  std::unique_ptr<hal::PosixSerialPort> port;
  std::unique_ptr<record::RecordingSerialPort> recorded_port;  // over `port`, the driver's, when recording
  std::unique_ptr<emtracker::Tracker> tracker;
  emtracker::PollSchedule schedule;  // when to poll: the Aurora's (poll_schedule.hpp), or often for a bird stream
};

// Every refusal is one sentence naming the option and the value.
core::Result<TrackerLink> open_tracker_link(const TrackerLinkOptions& options);

void print_link_counters(const emtracker::LinkCounters& c);

}  // namespace lapnav::appliance
