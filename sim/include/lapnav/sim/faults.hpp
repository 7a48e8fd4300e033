#pragma once
// Fault injection for the tracker emulators, from a spec such as
//   "crc=0.02,garbage=0.01,drop=0.02,late=0.01,error=0.01,jump=0.02,missing=2:0.5,oov=3:0.4,
//    partial=5:0.4,unplug=4:1,nosrom=0B"
// Rates are per reply (0..1). jump is a field distortion spike (metal near the generator): the
// first tool's reported position off by 10 mm in a random direction, in that reply only. Periodic faults are
// PERIOD:DURATION in seconds (the first tool is affected for DURATION at the end of every PERIOD). unplug=AT:DOWN
// closes the pty AT seconds after tracking starts and re-creates it DOWN seconds later (once). nosrom=HH makes PINIT of
// that port handle fail with ERROR13, notool=HH makes PENA of it fail with ERROR0D (no tool assigned to the port
// handle).
#include <optional>
#include <string>
#include <string_view>

#include "lapnav/core/result.hpp"

namespace lapnav::sim {

struct Periodic {
  double period_s = 0;
  double duration_s = 0;
  bool active(double t_s) const;
};

struct FaultSpec {
  double crc = 0, garbage = 0, drop = 0, late = 0, error = 0, jump = 0;
  std::optional<Periodic> missing, out_of_volume, partial;
  std::optional<Periodic> unplug;  // period_s = when, duration_s = how long
  std::optional<unsigned> no_srom_handle;
  std::optional<unsigned> no_tool_handle;
  bool any() const;
};

core::Result<FaultSpec> parse_fault_spec(std::string_view spec);
// The bird emulator models garbage, drop (a lost byte) and unplug only; the other faults
// are NDI concepts and are refused rather than silently ignored.
core::Status check_bird_faults(const FaultSpec& spec);

}  // namespace lapnav::sim
