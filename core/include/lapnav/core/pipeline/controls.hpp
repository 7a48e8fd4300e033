#pragma once
// The operating room's controls: a foot switch's pedals and GPIO buttons as a bit mask
// of inputs, mapped by the scene to actions, and the status lights the unit drives.
//   ControlMapper: an action fires once when any input of its binding goes from released to
//   pressed and stays pressed for the debounce time (a mechanical contact bounces for a few
//   milliseconds; a held pedal does not repeat). Pure, no allocation: the controls thread owns it.
//   status_light: what the LEDs say about the overlay's state: ok (shown, or switched off by the
//   surgeon), warning (hidden for a reason of the moment: the sensor out of view or out of the
//   volume, a pose rejected or stale, a high RMS), fault (the tracker link down, no video, no
//   calibration, no tracker data at all).
#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include "lapnav/core/pipeline/overlay_gate.hpp"

namespace lapnav::core {

enum class ControlAction : std::uint8_t { toggle_overlay, cycle_layers, capture_pose };
inline constexpr std::size_t kControlActions = 3;
std::string_view name(ControlAction a);

struct ControlBinding {
  std::uint32_t inputs = 0;  // the bits that trigger it
  ControlAction action = ControlAction::toggle_overlay;
};

class ControlMapper {
 public:
  static constexpr std::size_t kMaxBindings = 8;
  ControlMapper(std::span<const ControlBinding> bindings, std::int64_t debounce_ns);

  // The inputs as read at t (times non-decreasing); the actions that fired, in binding order.
  std::size_t update(std::uint32_t inputs, std::int64_t t_ns, std::span<ControlAction> fired);
  std::uint32_t stable_inputs() const { return stable_; }

 private:
  std::array<ControlBinding, kMaxBindings> bindings_{};
  std::size_t count_ = 0;
  std::int64_t debounce_ns_;
  std::uint32_t raw_ = 0, stable_ = 0;
  std::int64_t raw_since_ns_ = 0;
};

enum class StatusLight : std::uint8_t { ok, warning, fault };
std::string_view name(StatusLight s);
StatusLight status_light(HideReason r);

}  // namespace lapnav::core
