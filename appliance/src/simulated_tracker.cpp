#include "lapnav/appliance/simulated_tracker.hpp"

#include <unistd.h>

#include <filesystem>

#include "lapnav/sim/aurora_emulator.hpp"
#include "lapnav/sim/bird_emulator.hpp"

namespace lapnav::appliance {

core::Result<std::unique_ptr<SimulatedTracker>> SimulatedTracker::start(const DeviceUri& uri, const hal::Clock& clock,
                                                                        ToolMotion motion,
                                                                        std::optional<sim::JitterModel> jitter) {
  auto faults = sim::parse_fault_spec(uri.faults);
  if (!faults) return faults.error();
  auto d = std::unique_ptr<SimulatedTracker>(new SimulatedTracker);
  d->link_ = (std::filesystem::temp_directory_path() / ("lapnav-" + uri.sim_protocol + "-" + std::to_string(getpid())))
                 .string();
  if (uri.sim_protocol == "aurora") {
    sim::AuroraEmulatorConfig cfg{
        .seed = uri.seed, .faults = faults.value(), .link = d->link_, .motion = std::move(motion)};
    if (uri.tools > 0) cfg.tools = uri.tools;
    if (jitter) cfg.jitter = *jitter;
    d->emulator_ = std::make_unique<sim::AuroraEmulator>(clock, cfg);
  } else {
    if (auto s = sim::check_bird_faults(faults.value()); !s) return s.error();
    sim::BirdEmulatorConfig cfg{.seed = uri.seed,
                                .baud = uri.baud.value_or(115200),
                                .faults = faults.value(),
                                .link = d->link_,
                                .motion = std::move(motion)};
    if (uri.tools > 0) cfg.birds = uri.tools;
    if (jitter) cfg.jitter = *jitter;
    d->emulator_ = std::make_unique<sim::BirdEmulator>(clock, cfg);
  }
  if (auto ec = d->emulator_->open())
    return core::Error{core::ErrorKind::port_io, "cannot create the simulated device's pty: " + ec.message()};
  d->thread_ = hal::thread_on_clock(clock, [dev = d.get()] { dev->emulator_->run(dev->stop_); });
  return d;
}

SimulatedTracker::~SimulatedTracker() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

}  // namespace lapnav::appliance
