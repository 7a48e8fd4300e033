#pragma once
// A simulated NDI Aurora on a pty, written from docs/protocols.md §1.15: CRC-checked colon
// commands (ERROR04 on a bad CRC) and space-form commands, the 9600-baud power-up state,
// COMM rate changes, setup vs tracking mode (ERROR0C), the handle state machine with PHSR
// filters 00-04 and a dual-5DOF splitter whose second channel appears after the first is
// initialised, TX and BX replies with MISSING / out-of-volume / partial tools and a frame
// counter at 40 Hz, and a tool plugged in while tracking (system status 0x0040). Faults
// per faults.hpp.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "lapnav/sim/serial_device_emulator.hpp"
#include "lapnav/sim/trajectory.hpp"

namespace lapnav::sim {

struct AuroraEmulatorConfig {
  int tools = 2;           // 6DOF sensors on handles 0A, 0B, ...
  bool dual_5dof = false;  // add a dual-5DOF tool on a splitter (two more handles)
  std::uint64_t seed = 1;
  double frame_rate_hz = 40.0;
  double late_reply_ms = 150.0;   // how late a "late" reply comes (past the host's 100 ms)
  std::uint32_t first_frame = 0;  // frame counter at the first TSTART (near 2^32 to test the wrap)
  int initial_baud = 9600;        // a rate an earlier session left the device at (not after a power cycle)
  double hot_plug_s = 0;          // > 0: a further 6DOF tool is plugged in this long after TSTART
  int max_baud = 1228739;         // older firmware refuses faster COMM rates with ERROR06
  JitterModel jitter{};
  FaultSpec faults{};
  std::optional<std::string> link;
  // The true T_field_sensor of tool k (handle 0A + k) at host time t_ns, when a simulated world
  // moves the tools (sim/world.hpp); empty: the emulator's own seeded trajectory. A frame's
  // pose is then the world's at the frame's time on the host clock (TSTART's time plus the
  // frame's count of periods), plus the jitter.
  std::function<Pose(int tool, std::int64_t t_ns)> motion;
};

class AuroraEmulator final : public SerialDeviceEmulator {
 public:
  AuroraEmulator(const hal::Clock& clock, AuroraEmulatorConfig config);

  // What the emulator reports for port handle `handle` at frame `frame`: ground truth plus
  // that sample's jitter (5DOF handles: without roll). nullopt for an unknown handle. Depends
  // on the configuration only, so tests may call it while the emulator runs; not used with a
  // world's motion, whose poses depend on when tracking started.
  std::optional<Pose> reported_pose(std::uint8_t handle, std::uint32_t frame) const;

 protected:
  void on_bytes(std::span<const std::uint8_t> bytes) override;
  void on_tick(std::int64_t now_ns) override;
  void on_power_cycle() override;
  int device_baud() const override { return baud_; }
  // An Aurora answers what it cannot parse with ERROR01, at its own rate.
  void on_noise() override { reply("ERROR01"); }
  // docs/protocols.md §1.5: stop tracking, back to 9600 8N1, announce RESET; INIT is needed again.
  void on_break() override;

 private:
  struct Handle {
    std::uint8_t id;
    int tool;  // index into the trajectory
    bool five_dof;
    bool visible;  // a splitter's second channel hides until the first is initialised
    bool initialized = false;
    bool enabled = false;
  };
  void reset_state();
  void handle_command(const std::string& line);
  void reply(std::string_view payload);
  void tracking_reply(bool binary, std::uint16_t option);
  Pose pose_of(const Handle& h, std::uint32_t frame) const;
  Handle* find(std::uint8_t id);

  AuroraEmulatorConfig cfg_;
  Trajectory trajectory_;
  std::string line_;
  std::vector<Handle> handles_;
  int baud_ = 9600;
  int pending_baud_ = 0;  // COMM's new rate, taken up once OKAY is out
  bool initialized_ = false;
  bool tracking_ = false;
  std::int64_t t0_ns_ = 0;
  std::uint32_t frame0_ = 0;
  std::vector<std::uint8_t> late_bytes_;
  std::int64_t late_due_ns_ = 0;
  bool hot_plug_announced_ = false;
};

}  // namespace lapnav::sim
