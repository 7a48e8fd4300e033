#pragma once
// The operating room's controls behind hal (docs/devices.md "Controls": hidapi and libgpiod): a USB foot switch
// as a HID input device, and GPIO lines (buttons in, status LEDs out). One small interface each,
// so the simulated ones (sim/sim_controls.hpp) stand in for them unchanged.
#include <cstdint>
#include <memory>
#include <span>
#include <string>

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

// hidapi's hidraw backend: the first device with this vendor and product id. Null, and `why` one
// sentence, when there is none or it cannot be opened (permissions: config/udev).
std::unique_ptr<HidInput> open_hid_input(std::uint16_t vendor, std::uint16_t product, std::string& why);

// libgpiod: the chip by name, path, label or number, its lines requested as inputs and outputs
// (consumer "lapnav"). Null, and `why`, when the chip or a line is not there or is busy.
std::unique_ptr<GpioLines> open_gpio_lines(const std::string& chip, std::span<const unsigned> inputs, std::span<const unsigned> outputs,
                                           std::string& why);

}  // namespace lapnav::hal
