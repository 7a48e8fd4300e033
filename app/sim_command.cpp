// lapnav sim tracker / sim replay: a simulated Aurora or MiniBird, or a replayed capture, on
// a pty until SIGINT/SIGTERM.
#include <atomic>
#include <cstdio>
#include <memory>
#include <optional>
#include <thread>

#include "commands.hpp"
#include "lapnav/sim/aurora_emulator.hpp"
#include "lapnav/sim/bird_emulator.hpp"
#include "lapnav/sim/ndi_capture_replay.hpp"

namespace lapnav::app {
namespace {

struct SimOptions {
  std::string protocol = "aurora";
  int tools = 2;
  std::uint64_t seed = 1;
  std::string faults;
  std::string link;
  int baud = 115200;
  bool dual_5dof = false;
};

int serve(sim::SerialDeviceEmulator& emulator, const std::optional<std::string>& link);

int run_sim(const SimOptions& o) {
  auto faults = sim::parse_fault_spec(o.faults);
  if (!faults) {
    std::fprintf(stderr, "lapnav sim tracker: %s\n", faults.error().message.c_str());
    return 2;
  }
  if (o.protocol == "minibird") {
    if (auto s = sim::check_bird_faults(faults.value()); !s) {
      std::fprintf(stderr, "lapnav sim tracker: %s\n", s.error().message.c_str());
      return 2;
    }
  }
  std::optional<std::string> link;
  if (!o.link.empty()) link = o.link;
  std::unique_ptr<sim::SerialDeviceEmulator> emulator;
  if (o.protocol == "aurora") {
    emulator = std::make_unique<sim::AuroraEmulator>(
        hal::monotonic_clock(),
        sim::AuroraEmulatorConfig{
            .tools = o.tools, .dual_5dof = o.dual_5dof, .seed = o.seed, .faults = faults.value(), .link = link});
  } else {
    emulator = std::make_unique<sim::BirdEmulator>(
        hal::monotonic_clock(),
        sim::BirdEmulatorConfig{
            .birds = o.tools, .seed = o.seed, .baud = o.baud, .faults = faults.value(), .link = link});
  }
  return serve(*emulator, link);
}

// Opens the device's pty, prints its slave path and serves until SIGINT/SIGTERM.
int serve(sim::SerialDeviceEmulator& emulator, const std::optional<std::string>& link) {
  if (auto ec = emulator.open()) {
    std::fprintf(stderr, "lapnav sim tracker: cannot create the pty%s: %s\n",
                 link ? (" or the link " + *link).c_str() : "", ec.message().c_str());
    return 1;
  }
  // The slave path, as a host would open it; after a simulated cable pull it changes and only
  // the --link path stays.
  std::printf("%s\n", emulator.slave_path().c_str());
  std::fflush(stdout);
  std::atomic<bool> stop{false};
  std::thread watcher([&] {
    while (!stop_requested()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    stop = true;
  });
  const auto ec = emulator.run(stop);
  stop = true;
  watcher.join();
  if (ec) {
    std::fprintf(stderr, "lapnav sim tracker: the pty could not be re-created: %s\n", ec.message().c_str());
    return 1;
  }
  return 0;
}

int run_replay(const std::string& capture, bool raw, const std::string& link_path) {
  auto cap = io::read_serial_capture(capture, raw ? io::CaptureEncoding::raw : io::CaptureEncoding::escaped);
  if (!cap) {
    std::fprintf(stderr, "lapnav sim replay: %s\n", cap.error().message.c_str());
    return 1;
  }
  for (const auto& m : cap.value().length_mismatches)
    std::fprintf(stderr, "lapnav sim replay: warning: %s\n", m.c_str());
  std::optional<std::string> link;
  if (!link_path.empty()) link = link_path;
  sim::NdiCaptureReplay replay(hal::monotonic_clock(), std::move(cap.value()), link);
  return serve(replay, link);
}

}  // namespace

Command add_sim_replay_command(CLI::App& sim) {
  auto capture = std::make_shared<std::string>();
  auto link = std::make_shared<std::string>();
  auto raw = std::make_shared<bool>(false);
  CLI::App* cmd = sim.add_subcommand("replay", "answer an NDI host from a recorded IGSTK capture on a pty");
  cmd->add_option("capture", *capture, "capture file (IGSTK 'N. command[len]' log)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_flag("--raw", *raw, "bytes are raw (.bin logs), not \\xHH-escaped");
  cmd->add_option("--link", *link, "also make a symlink to the pty at this path");
  return [=] { return run_replay(*capture, *raw, *link); };
}

Command add_sim_tracker_command(CLI::App& sim) {
  auto o = std::make_shared<SimOptions>();
  CLI::App* cmd = sim.add_subcommand("tracker", "a simulated tracker on a pty; prints the port path");
  cmd->add_option("--protocol", o->protocol, "aurora or minibird")->check(CLI::IsMember({"aurora", "minibird"}));
  cmd->add_option("--tools", o->tools, "Aurora 6DOF sensors, or birds on the FBB")->check(CLI::Range(1, 14));
  cmd->add_option("--seed", o->seed, "trajectory and fault seed");
  cmd->add_option("--faults", o->faults, "e.g. crc=0.02,drop=0.01,missing=2:0.5,unplug=4:1 (see sim/faults.hpp)");
  cmd->add_option("--link", o->link, "also make a symlink to the pty at this path");
  cmd->add_option("--baud", o->baud, "minibird: the DIP-switch rate");
  cmd->add_flag("--dual-5dof", o->dual_5dof, "aurora: add a dual-5DOF tool on a splitter");
  return [o] { return run_sim(*o); };
}

}  // namespace lapnav::app
