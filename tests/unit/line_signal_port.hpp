#pragma once
// The real pty port, except that the line signals a pty cannot carry, serial break and RTS,
// reach the emulator on the other end, as they would reach a device over a real cable.
#include <string>

#include "lapnav/hal/posix_serial_port.hpp"
#include "lapnav/sim/serial_device_emulator.hpp"

class LineSignalPort final : public lapnav::hal::SerialPort {
 public:
  LineSignalPort(const std::string& path, lapnav::sim::SerialDeviceEmulator& device,
                 const lapnav::hal::Clock& clock = lapnav::hal::monotonic_clock())
      : port_(path, clock), device_(device) {}
  std::error_code open(const lapnav::hal::SerialSettings& s) override { return port_.open(s); }
  void close() override { port_.close(); }
  bool is_open() const override { return port_.is_open(); }
  std::error_code configure(const lapnav::hal::SerialSettings& s) override { return port_.configure(s); }
  const lapnav::hal::SerialSettings& settings() const override { return port_.settings(); }
  lapnav::hal::IoResult write(std::span<const std::uint8_t> b) override { return port_.write(b); }
  lapnav::hal::IoResult read(std::span<std::uint8_t> b, std::chrono::milliseconds t) override {
    return port_.read(b, t);
  }
  std::error_code flush_input() override { return port_.flush_input(); }
  std::error_code send_break() override {
    ++breaks;
    device_.serial_break();
    return {};
  }
  std::error_code set_rts(bool asserted) override {
    rts_changes += 1;
    device_.set_rts(asserted);
    return {};
  }
  const std::string& path() const override { return port_.path(); }
  int breaks = 0;
  int rts_changes = 0;

 private:
  lapnav::hal::PosixSerialPort port_;
  lapnav::sim::SerialDeviceEmulator& device_;
};
