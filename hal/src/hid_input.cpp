#include <hidapi.h>

#include <cstdio>

#include "lapnav/hal/or_controls.hpp"

namespace lapnav::hal {
namespace {

class HidapiInput final : public HidInput {
 public:
  HidapiInput(hid_device* device, std::string name) : device_(device), name_(std::move(name)) {}
  ~HidapiInput() override { hid_close(device_); }
  int read(std::span<std::uint8_t> report, int timeout_ms) override {
    const int n = hid_read_timeout(device_, report.data(), report.size(), timeout_ms);
    return n < 0 ? -1 : n;
  }
  const std::string& name() const override { return name_; }

 private:
  hid_device* device_;
  std::string name_;
};

}  // namespace

std::error_code open_hid_input(std::uint16_t vendor, std::uint16_t product, std::unique_ptr<HidInput>& out) {
  char id[16];
  std::snprintf(id, sizeof id, "%04x:%04x", vendor, product);
  if (hid_init() != 0) return std::make_error_code(std::errc::not_supported);
  hid_device* device = hid_open(vendor, product, nullptr);
  if (!device) return std::make_error_code(std::errc::no_such_device);
  out = std::make_unique<HidapiInput>(device, std::string("hid:") + id);
  return {};
}

}  // namespace lapnav::hal
