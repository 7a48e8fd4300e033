#pragma once
// A sim: tracker (device_uri.hpp): the emulator serves a pty from its own thread, on `clock`, for
// as long as this lives. Its link keeps the path stable across a simulated cable pull. With a world's
// motion (sim/world.hpp), the Aurora's tools or the birds move as the world says.
#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "lapnav/appliance/device_uri.hpp"
#include "lapnav/core/result.hpp"
#include "lapnav/sim/serial_device_emulator.hpp"
#include "lapnav/sim/trajectory.hpp"

namespace lapnav::appliance {

using ToolMotion = std::function<sim::Pose(int tool, std::int64_t t_ns)>;

class SimulatedTracker {
 public:
  static core::Result<std::unique_ptr<SimulatedTracker>> start(const DeviceUri& uri, const hal::Clock& clock,
                                                               ToolMotion motion = {},
                                                               std::optional<sim::JitterModel> jitter = {});
  ~SimulatedTracker();
  const std::string& path() const { return link_; }

 private:
  SimulatedTracker() = default;
  std::unique_ptr<sim::SerialDeviceEmulator> emulator_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::string link_;
};

}  // namespace lapnav::appliance
