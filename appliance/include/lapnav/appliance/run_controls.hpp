#pragma once
// The controls thread of the loop (docs/architecture.md "The real-time loop"): it
// reads the foot switch (hidapi) and the GPIO buttons (libgpiod), or their simulated stand-ins,
// maps their presses to actions through the scene's bindings (core/pipeline/controls.hpp), and
// counts each action in an atomic the render thread compares with what it has applied: no lock,
// no queue to fill. It lights the status LED the render thread asks for, when that changes.
#include <array>
#include <atomic>
#include <memory>
#include <thread>
#include <vector>

#include "lapnav/appliance/scene_config.hpp"
#include "lapnav/core/pipeline/controls.hpp"
#include "lapnav/hal/or_controls.hpp"
#include "lapnav/hal/realtime.hpp"

namespace lapnav::appliance {

struct ControlsShared {
  std::array<std::atomic<std::uint32_t>, core::kControlActions> fired{};  // per action, ever
  std::atomic<std::uint8_t> light{static_cast<std::uint8_t>(core::StatusLight::fault)};
};

struct LightChange {
  std::int64_t t_ns;
  core::StatusLight light;
};

class ControlsThread {
 public:
  // Opens the scene's devices (one sentence when one cannot be) and starts the thread, on
  // `clock`; t0_ns is when a simulated device's script begins.
  static core::Result<std::unique_ptr<ControlsThread>> start(const SceneConfig& scene, std::int64_t t0_ns,
                                                             ControlsShared& shared, hal::RealtimeReport& report,
                                                             const hal::Clock& clock);
  ~ControlsThread();  // stops and joins
  // The LED changes lit, after the thread has stopped (the run's end).
  const std::vector<LightChange>& light_changes() const { return changes_; }
  std::uint64_t device_losses() const { return losses_; }
  void stop();

 private:
  ControlsThread() = default;
  void loop(hal::RealtimeReport& report);
  ControlsShared* shared_ = nullptr;
  const hal::Clock* clock_ = nullptr;
  std::unique_ptr<hal::HidInput> foot_;
  std::unique_ptr<hal::GpioLines> gpio_;
  std::unique_ptr<core::ControlMapper> foot_map_, gpio_map_;
  std::vector<core::StatusLight> leds_;  // output bit k lights leds_[k]
  std::vector<LightChange> changes_;     // preallocated; the thread appends
  std::uint64_t losses_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// The render thread's side: the actions counted since it last looked, applied to what it draws.
//   toggle_overlay  the overlay off (hidden, reason switched_off) or on again;
//   cycle_layers    the next of: all the overlay's layers, then each alone (volume, labels, tools);
//   capture_pose    a pose to take with the next frame.
class OverlayControls {
 public:
  OverlayControls(bool volume, bool labels, bool tools);
  // Reads the counts; returns the layers to show (1 volume, 2 labels, 4 tools) and whether one
  // more pose is to be captured. Lock-free, no allocation.
  void apply(ControlsShared& shared, std::array<std::uint32_t, core::kControlActions>& applied_total);
  bool overlay_on() const { return overlay_on_; }
  std::uint8_t layers() const { return states_[state_]; }
  bool take_capture() { return captures_ > 0 ? (--captures_, true) : false; }

 private:
  std::array<std::uint8_t, 4> states_{};
  std::size_t count_ = 1, state_ = 0;
  std::array<std::uint32_t, core::kControlActions> seen_{};
  bool overlay_on_ = true;
  std::uint32_t captures_ = 0;
};

}  // namespace lapnav::appliance
