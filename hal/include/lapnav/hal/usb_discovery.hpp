#pragma once
// Finds candidate tracker serial lines: USB devices whose vendor:product id is a known
// USB-serial bridge, mapped to their /dev/tty* node through sysfs.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <system_error>
#include <vector>

namespace lapnav::hal {

struct UsbId {
  std::uint16_t vendor;
  std::uint16_t product;
  const char* what;
};

// USB-serial bridges seen in front of NDI SCUs and Ascension birds. The NDI host converter
// and most RS-232 adapters are FTDI parts; the exact ids must be confirmed on each unit.
std::span<const UsbId> known_tracker_usb_ids();

struct UsbSerialCandidate {
  std::uint16_t vendor = 0;
  std::uint16_t product = 0;
  std::string usb_path;    // sysfs name, e.g. "1-1.2"
  std::string tty_device;  // e.g. "/dev/ttyUSB0"; empty when no tty driver is bound
  std::string what;
};

// The tty nodes under one USB device's interfaces in a sysfs tree (root is normally "/sys";
// tests pass a fabricated tree). Handles both usb-serial (…:1.0/ttyUSB0) and cdc-acm
// (…:1.0/tty/ttyACM0) layouts.
std::vector<std::string> tty_nodes_for_usb_device(const std::filesystem::path& sysfs_root, const std::string& usb_path);

// Enumerates the bus with libusb. An error only when libusb itself cannot start.
std::error_code discover_tracker_ports(std::vector<UsbSerialCandidate>& out,
                                       const std::filesystem::path& sysfs_root = "/sys");

}  // namespace lapnav::hal
