#include "lapnav/core/pipeline/controls.hpp"

#include <algorithm>

namespace lapnav::core {

std::string_view name(ControlAction a) {
  switch (a) {
    case ControlAction::toggle_overlay: return "toggle_overlay";
    case ControlAction::cycle_layers: return "cycle_layers";
    case ControlAction::capture_pose: return "capture_pose";
  }
  return "?";
}

ControlMapper::ControlMapper(std::span<const ControlBinding> bindings, std::int64_t debounce_ns)
    : debounce_ns_(debounce_ns) {
  count_ = std::min(bindings.size(), kMaxBindings);
  std::copy_n(bindings.begin(), count_, bindings_.begin());
}

std::size_t ControlMapper::update(std::uint32_t inputs, std::int64_t t_ns, std::span<ControlAction> fired) {
  if (inputs != raw_) {
    raw_ = inputs;
    raw_since_ns_ = t_ns;
  }
  if (raw_ == stable_ || t_ns - raw_since_ns_ < debounce_ns_) return 0;
  const std::uint32_t pressed = raw_ & ~stable_;
  stable_ = raw_;
  std::size_t n = 0;
  for (std::size_t i = 0; i < count_ && n < fired.size(); ++i)
    if (pressed & bindings_[i].inputs) fired[n++] = bindings_[i].action;
  return n;
}

std::string_view name(StatusLight s) {
  switch (s) {
    case StatusLight::ok: return "ok";
    case StatusLight::warning: return "warning";
    case StatusLight::fault: return "fault";
  }
  return "?";
}

StatusLight status_light(HideReason r) {
  switch (r) {
    case HideReason::none:
    case HideReason::switched_off: return StatusLight::ok;
    case HideReason::tool_missing:
    case HideReason::out_of_volume:
    case HideReason::frame_too_old:
    case HideReason::pose_stale:
    case HideReason::gate_rejected:
    case HideReason::pose_unconfirmed:
    case HideReason::partially_out:
    case HideReason::high_rms: return StatusLight::warning;
    case HideReason::no_calibration:
    case HideReason::tracker_link_down:
    case HideReason::no_tracker_data:
    case HideReason::no_video: return StatusLight::fault;
  }
  return StatusLight::fault;
}

}  // namespace lapnav::core
