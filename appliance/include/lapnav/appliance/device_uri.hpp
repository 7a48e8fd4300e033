#pragma once
// Device selection (docs/architecture.md "Conventions"): a plain path, `auto`, or a URI
//   serial:/dev/ttyUSB0?baud=921600   a serial port, optionally with its rate
//   pty:/tmp/lapnav-aurora            a pty (or its link) someone else serves
//   sim:aurora?tools=3&seed=7&faults=crc=0.02,drop=0.01   an emulator in this process
//   sim:minibird?tools=2&baud=38400
// Parameters follow `?`, separated by `&`; a value may itself contain `=` and `,`.
#include <map>
#include <optional>
#include <string>
#include <string_view>

#include "lapnav/core/result.hpp"

namespace lapnav::appliance {

struct DeviceUri {
  enum class Kind { path, automatic, simulated };
  Kind kind = Kind::path;
  std::string path;          // path kind: the device node
  std::string sim_protocol;  // simulated kind: aurora or minibird
  std::optional<int> baud;
  int tools = 0;  // simulated: 0 = the emulator's default
  std::uint64_t seed = 1;
  std::string faults;
};

core::Result<DeviceUri> parse_device_uri(std::string_view text);

}  // namespace lapnav::appliance
