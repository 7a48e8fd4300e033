#pragma once
// The operating room's controls behind hal (docs/devices.md "Controls": hidapi and libgpiod): a USB foot switch
// as a HID input device, and GPIO lines (buttons in, status LEDs out). One small interface each,
// so the simulated ones (sim/sim_controls.hpp) stand in for them unchanged.
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <system_error>

namespace lapnav::hal {

class HidInput {
 public:
  virtual ~HidInput() = default;
  // The next input report within timeout_ms: its length, 0 when none came, -1 when the device
  // is gone (unplugged).
  virtual int read(std::span<std::uint8_t> report, int timeout_ms) = 0;
  virtual const std::string& name() const = 0;
};

class GpioLines {
 public:
  virtual ~GpioLines() = default;
  // The input lines as a bit mask (bit k: the k-th input line given, 1 = active); false on failure.
  virtual bool read_inputs(std::uint32_t& bits) = 0;
  // The output lines from a bit mask (bit k: the k-th output line); false on failure.
  virtual bool write_outputs(std::uint32_t bits) = 0;
  virtual const std::string& name() const = 0;
};

// hidapi's hidraw backend: the first device with this vendor and product id, into `out`.
// not_supported: hidapi cannot start; no_such_device: none is there or it cannot be opened
// (hidapi does not tell which: permissions come from config/udev).
std::error_code open_hid_input(std::uint16_t vendor, std::uint16_t product, std::unique_ptr<HidInput>& out);

// libgpiod: the chip by name, path, label or number, its lines requested as inputs and outputs
// (consumer "lapnav"), into `out`. invalid_argument: more than 32 of either; no_such_device: no
// chip by that name; otherwise libgpiod's errno: a line not on the chip (EINVAL), lines another
// program holds (EBUSY).
std::error_code open_gpio_lines(const std::string& chip, std::span<const unsigned> inputs,
                                std::span<const unsigned> outputs, std::unique_ptr<GpioLines>& out);

}  // namespace lapnav::hal
