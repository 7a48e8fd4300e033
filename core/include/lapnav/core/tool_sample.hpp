#pragma once
// One tracker reading of one tool, as every driver emits it. Fixed size, no heap: the
// tracker thread fills preallocated arrays of these.
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace lapnav::core {

enum class ToolStatus : std::uint8_t {
  ok,             // pose valid, inside the characterised volume
  missing,        // tool enabled but not seen this frame
  disabled,       // port handle not enabled
  out_of_volume,  // outside the characterised volume: pose not trustworthy, not reported
  partial,        // partially out of volume: pose reported, flagged
  rejected,       // filtered streams only: the filter's gate refused the measurement; the pose
                  // given is the filter's prediction, flagged (docs/architecture.md "Safety rules")
};

std::string_view to_string(ToolStatus s);
std::optional<ToolStatus> tool_status_from_string(std::string_view name);

struct ToolSample {
  std::int64_t t_sample_ns = 0;    // host CLOCK_MONOTONIC when the device measured (clock model)
  std::int64_t t_receive_ns = 0;   // host CLOCK_MONOTONIC when the reply was complete
  bool clock_suspect = false;      // t_receive disagreed with the device clock model (counted)
  std::uint32_t device_frame = 0;  // Aurora frame number; for birds, the driver's record count
  std::array<char, 12> tool{};     // NUL-terminated name: NDI port handle "0A", bird "bird1"
  ToolStatus status = ToolStatus::missing;
  std::uint32_t device_flags = 0;  // raw port status (NDI) or button byte (bird)
  bool has_position = false;
  bool has_orientation = false;
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();            // T_field_sensor translation
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // T_field_sensor, unit
  std::optional<double> quality;  // NDI RMS error (mm); absent where the device has none

  std::string_view tool_name() const { return {tool.data()}; }
  void set_tool_name(std::string_view name);
  bool has_pose() const { return status == ToolStatus::ok || status == ToolStatus::partial; }
};

inline std::string_view to_string(ToolStatus s) {
  switch (s) {
    case ToolStatus::ok: return "ok";
    case ToolStatus::missing: return "missing";
    case ToolStatus::disabled: return "disabled";
    case ToolStatus::out_of_volume: return "out_of_volume";
    case ToolStatus::partial: return "partial";
    case ToolStatus::rejected: return "rejected";
  }
  return "?";
}

inline std::optional<ToolStatus> tool_status_from_string(std::string_view name) {
  for (auto s : {ToolStatus::ok, ToolStatus::missing, ToolStatus::disabled, ToolStatus::out_of_volume,
                 ToolStatus::partial, ToolStatus::rejected})
    if (to_string(s) == name) return s;
  return std::nullopt;
}

inline void ToolSample::set_tool_name(std::string_view name) {
  const std::size_t n = std::min(name.size(), tool.size() - 1);
  std::copy_n(name.begin(), n, tool.begin());
  tool[n] = '\0';
}

}  // namespace lapnav::core
