#pragma once
// A simulated Ascension MiniBird / Flock of Birds on a pty, written from docs/protocols.md §2:
// one-byte commands with data bytes, RS232-TO-FBB addressing (0xF0+a), EXAMINE/CHANGE VALUE
// for the parameters the driver uses (status, revision, scaling, model, group mode,
// auto-config, hemisphere), every record format, POINT and STREAM (at up to 144 Hz), group
// mode with address bytes, and the DIP-switch baud rate (a host at another rate gets
// garbage). Faults: garbage bursts, dropped bytes (phasing errors), cable pull.
#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "lapnav/emtracker/bird_codec.hpp"
#include "lapnav/sim/serial_device_emulator.hpp"
#include "lapnav/sim/trajectory.hpp"

namespace lapnav::sim {

struct BirdEmulatorConfig {
  int birds = 1;
  std::uint64_t seed = 1;
  int baud = 115200;            // the DIP switches
  double rate_hz = 144.0;       // MiniBird's top measurement rate
  bool extended_range = false;  // position scaling parameter 3 = 1 (72 in)
  JitterModel jitter{};
  FaultSpec faults{};
  std::optional<std::string> link;
  // The true T_field_sensor of bird k + 1 at host time t_ns, when a simulated world moves the
  // birds (sim/world.hpp); empty: the emulator's own trajectory. A record's pose is the world's
  // when it is sent (a bird streams what it just measured), plus the jitter.
  std::function<Pose(int bird, std::int64_t t_ns)> motion;
};

class BirdEmulator final : public SerialDeviceEmulator {
 public:
  BirdEmulator(const hal::Clock& clock, BirdEmulatorConfig config);
  // The pose bird `address` (1-based) reported in its record number `index` (0-based, per
  // bird, counted from power-up). Depends on the configuration only: callable while it runs.
  Pose reported_pose(int address, std::uint32_t index) const;

 protected:
  void on_bytes(std::span<const std::uint8_t> bytes) override;
  void on_tick(std::int64_t now_ns) override;
  void on_power_cycle() override;
  int device_baud() const override { return cfg_.baud; }
  // RTS high holds the bird in reset: silent, deaf; RTS low restarts it (docs/protocols.md §2.1).
  void on_rts(bool asserted) override;

 private:
  void reset_state();
  void execute(const std::vector<std::uint8_t>& cmd, int address);
  std::size_t command_length(const std::vector<std::uint8_t>& cmd) const;
  void emit_frame();
  void emit_record(int address);

  BirdEmulatorConfig cfg_;
  Trajectory trajectory_;
  std::vector<std::uint8_t> cmd_;
  int target_ = 0;  // FBB address of the next command, 0 = the master
  std::array<emtracker::bird::RecordFormat, 16> format_{};
  std::array<std::uint32_t, 16> sent_{};
  bool group_mode_ = false;
  bool button_mode_ = false;
  bool streaming_ = false;
  std::int64_t stream_t0_ns_ = 0;
  std::uint64_t frames_streamed_ = 0;
  std::uint8_t error_code_ = 0;
  bool held_in_reset_ = false;
};

}  // namespace lapnav::sim
