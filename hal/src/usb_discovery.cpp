#include "lapnav/hal/usb_discovery.hpp"

#include <libusb.h>

#include <algorithm>
#include <array>

namespace lapnav::hal {
namespace fs = std::filesystem;

std::span<const UsbId> known_tracker_usb_ids() {
  static constexpr std::array kIds{
      UsbId{0x0403, 0x6001, "FTDI FT232 USB-serial (NDI host USB converter, RS-232 adapters)"},
      UsbId{0x0403, 0x6010, "FTDI FT2232 USB-serial"},
      UsbId{0x0403, 0x6014, "FTDI FT232H USB-serial"},
      UsbId{0x067b, 0x2303, "Prolific PL2303 USB-serial"},
      UsbId{0x10c4, 0xea60, "Silicon Labs CP210x USB-serial"},
  };
  return kIds;
}

std::vector<std::string> tty_nodes_for_usb_device(const fs::path& sysfs_root, const std::string& usb_path) {
  std::vector<std::string> nodes;
  const fs::path dev = sysfs_root / "bus/usb/devices" / usb_path;
  std::error_code ec;
  for (const auto& iface : fs::directory_iterator(dev, ec)) {
    const std::string name = iface.path().filename().string();
    if (name.rfind(usb_path + ":", 0) != 0) continue;  // interfaces are "<path>:<cfg>.<if>"
    for (const auto& entry : fs::directory_iterator(iface.path(), ec)) {
      const std::string n = entry.path().filename().string();
      if (n.rfind("ttyUSB", 0) == 0) nodes.push_back("/dev/" + n);
      if (n == "tty") {
        for (const auto& acm : fs::directory_iterator(entry.path(), ec))
          nodes.push_back("/dev/" + acm.path().filename().string());
      }
    }
  }
  std::sort(nodes.begin(), nodes.end());
  return nodes;
}

std::error_code discover_tracker_ports(std::vector<UsbSerialCandidate>& out, const fs::path& sysfs_root) {
  libusb_context* ctx = nullptr;
  if (libusb_init(&ctx) != 0) return std::make_error_code(std::errc::no_such_device);
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx, &list);
  for (ssize_t i = 0; i < n; ++i) {
    libusb_device_descriptor desc{};
    if (libusb_get_device_descriptor(list[i], &desc) != 0) continue;
    const auto ids = known_tracker_usb_ids();
    const auto id = std::find_if(ids.begin(), ids.end(), [&](const UsbId& u) {
      return u.vendor == desc.idVendor && u.product == desc.idProduct;
    });
    if (id == ids.end()) continue;
    std::array<std::uint8_t, 8> ports{};
    const int depth = libusb_get_port_numbers(list[i], ports.data(), static_cast<int>(ports.size()));
    std::string path = std::to_string(libusb_get_bus_number(list[i])) + "-";
    for (int d = 0; d < depth; ++d) {
      if (d > 0) path += '.';
      path += std::to_string(ports[d]);
    }
    const auto ttys = tty_nodes_for_usb_device(sysfs_root, path);
    auto add = [&](const std::string& tty) {
      UsbSerialCandidate c;
      c.vendor = id->vendor;
      c.product = id->product;
      c.usb_path = path;
      c.tty_device = tty;
      c.what = id->what;
      out.push_back(std::move(c));
    };
    if (ttys.empty()) add("");
    for (const auto& tty : ttys) add(tty);
  }
  if (n >= 0) libusb_free_device_list(list, 1);
  libusb_exit(ctx);
  return {};
}

}  // namespace lapnav::hal
