#pragma once
// A replay device: answers an NDI host from a real capture (io/serial_capture.hpp), so the
// unchanged driver meets bytes a real Aurora or Polaris sent. Matching rule, within the
// current recorded session (up to the next INIT): a command is answered with the reply of
// the next exchange that has exactly the same command; failing that, the next one with the
// same command name (VER:4 gets the recorded VER:0 answer); failing that, ERROR01. The
// capture is consumed in order; when it is used up the device falls silent.
#include "lapnav/io/serial_capture.hpp"
#include "lapnav/sim/serial_device_emulator.hpp"

namespace lapnav::sim {

class NdiCaptureReplay final : public SerialDeviceEmulator {
 public:
  NdiCaptureReplay(const hal::Clock& clock, io::SerialCapture capture, std::optional<std::string> link = {});
  // Commands answered by name rather than by exact match (readable from any thread).
  std::size_t substitutions() const { return substitutions_.load(); }

 protected:
  void on_bytes(std::span<const std::uint8_t> bytes) override;
  void on_tick(std::int64_t) override {}
  void on_power_cycle() override { cursor_ = 0; }
  int device_baud() const override { return baud_; }

 private:
  void answer(const std::string& command);
  io::SerialCapture capture_;
  std::size_t cursor_ = 0;
  std::string line_;
  int baud_ = 9600;
  std::atomic<std::size_t> substitutions_{0};
};

}  // namespace lapnav::sim
