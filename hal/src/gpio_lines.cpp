#include <gpiod.h>

#include <cerrno>
#include <cstring>
#include <vector>

#include "lapnav/hal/or_controls.hpp"

namespace lapnav::hal {
namespace {

std::error_code last_error() { return {errno, std::system_category()}; }

class GpiodLines final : public GpioLines {
 public:
  GpiodLines(gpiod_chip* chip, std::string name) : chip_(chip), name_(std::move(name)) {
    gpiod_line_bulk_init(&inputs_);
    gpiod_line_bulk_init(&outputs_);
  }
  ~GpiodLines() override { gpiod_chip_close(chip_); }  // releases the lines too

  std::error_code request(std::span<const unsigned> inputs, std::span<const unsigned> outputs) {
    const auto get = [&](std::span<const unsigned> offsets, gpiod_line_bulk& bulk) {
      if (offsets.empty()) return true;
      std::vector<unsigned> v(offsets.begin(), offsets.end());
      return gpiod_chip_get_lines(chip_, v.data(), static_cast<unsigned>(v.size()), &bulk) == 0;
    };
    if (!get(inputs, inputs_) || !get(outputs, outputs_)) return last_error();
    if (!inputs.empty() && gpiod_line_request_bulk_input(&inputs_, "lapnav") != 0) return last_error();
    std::vector<int> off(outputs.size(), 0);
    if (!outputs.empty() && gpiod_line_request_bulk_output(&outputs_, "lapnav", off.data()) != 0) return last_error();
    return {};
  }
  bool read_inputs(std::uint32_t& bits) override {
    int values[32] = {};
    if (gpiod_line_bulk_num_lines(&inputs_) == 0) return (bits = 0, true);
    if (gpiod_line_get_value_bulk(&inputs_, values) != 0) return false;
    bits = 0;
    for (unsigned k = 0; k < gpiod_line_bulk_num_lines(&inputs_) && k < 32; ++k) bits |= (values[k] ? 1u : 0u) << k;
    return true;
  }
  bool write_outputs(std::uint32_t bits) override {
    int values[32] = {};
    const unsigned n = gpiod_line_bulk_num_lines(&outputs_);
    if (n == 0) return true;
    for (unsigned k = 0; k < n && k < 32; ++k) values[k] = (bits >> k) & 1u;
    return gpiod_line_set_value_bulk(&outputs_, values) == 0;
  }
  const std::string& name() const override { return name_; }

 private:
  gpiod_chip* chip_;
  std::string name_;
  gpiod_line_bulk inputs_, outputs_;
};

}  // namespace

std::error_code open_gpio_lines(const std::string& chip, std::span<const unsigned> inputs,
                                std::span<const unsigned> outputs, std::unique_ptr<GpioLines>& out) {
  if (inputs.size() > 32 || outputs.size() > 32) return std::make_error_code(std::errc::invalid_argument);
  gpiod_chip* c = gpiod_chip_open_lookup(chip.c_str());
  if (!c) return std::make_error_code(std::errc::no_such_device);  // by none of its names
  auto lines = std::make_unique<GpiodLines>(c, "gpio:" + chip);
  if (const auto e = lines->request(inputs, outputs)) return e;
  out = std::move(lines);
  return {};
}

}  // namespace lapnav::hal
