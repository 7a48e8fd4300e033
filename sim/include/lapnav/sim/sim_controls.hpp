#pragma once
// Simulated operating-room controls behind the hal interfaces (hal/or_controls.hpp), scripted
// from the scene: a script "2.0:01,2.3:00,5:04" says that from 2.0 s after the start the inputs
// are 0x01 (a pedal or button down), from 2.3 s 0x00 (released), from 5 s 0x04, as a hex mask.
//   SimFootSwitch reports like a HID foot switch: one report each time the pedals change, its
//   first byte the mask, nothing in between (read() waits for the next change or the timeout).
//   SimGpio holds its inputs to the script and records every output written, with its time, so
//   tests can see the status LEDs.
#include <cstdint>
#include <mutex>
#include <string_view>
#include <vector>

#include "lapnav/core/result.hpp"
#include "lapnav/hal/clock.hpp"
#include "lapnav/hal/or_controls.hpp"

namespace lapnav::sim {

struct InputStep {
  double at_s = 0;
  std::uint32_t inputs = 0;
};
// Steps in time order; a malformed item, a time going back, is refused naming it.
core::Result<std::vector<InputStep>> parse_input_script(std::string_view script);

class SimFootSwitch final : public hal::HidInput {
 public:
  SimFootSwitch(const hal::Clock& clock, std::vector<InputStep> script, std::int64_t t0_ns);
  int read(std::span<std::uint8_t> report, int timeout_ms) override;
  const std::string& name() const override { return name_; }

 private:
  const hal::Clock& clock_;
  std::vector<InputStep> script_;
  std::int64_t t0_ns_;
  std::size_t next_ = 0;
  std::string name_ = "sim:foot_switch";
};

class SimGpio final : public hal::GpioLines {
 public:
  SimGpio(const hal::Clock& clock, std::vector<InputStep> script, std::int64_t t0_ns);
  bool read_inputs(std::uint32_t& bits) override;
  bool write_outputs(std::uint32_t bits) override;
  const std::string& name() const override { return name_; }

  struct Output {
    std::int64_t t_ns;
    std::uint32_t bits;
  };
  std::vector<Output> outputs() const;  // every write, in order

 private:
  const hal::Clock& clock_;
  std::vector<InputStep> script_;
  std::int64_t t0_ns_;
  mutable std::mutex mutex_;
  std::vector<Output> outputs_;
  std::string name_ = "sim:gpio";
};

}  // namespace lapnav::sim
