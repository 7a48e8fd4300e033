#pragma once
// Ascension MiniBird / Flock of Birds session (docs/protocols.md §2.11). The line runs at the
// rate set by the bird's DIP switches (no negotiation). Sequence: RTS reset where the cable
// carries RTS, POINT to leave any stream, EXAMINE 1 (revision: proves a bird answers), for
// several birds FBB AUTO-CONFIG (CHANGE 50) and GROUP MODE (CHANGE 35), then per bird
// (RS232-TO-FBB prefix 0xF0+a) EXAMINE 3 (position scaling: 36 or 72 in) and the record
// format command. Tracking: STREAM (@) and read records continuously, or POINT (B) per read.
#include <array>
#include <cstdint>

#include "lapnav/emtracker/bird_codec.hpp"
#include "lapnav/emtracker/tracker.hpp"
#include "lapnav/hal/clock.hpp"

namespace lapnav::emtracker {

struct BirdConfig {
  int baud = 115200;
  int birds = 1;  // FBB addresses 1..birds
  bird::RecordFormat format = bird::RecordFormat::position_quaternion;
  bool stream = true;
  int rts_reset_ms = 1000;  // RTS held high, then the bird needs wake_ms (docs/protocols.md §2.10)
  int wake_ms = 2000;
  int autoconfig_ms = 600;
  int command_timeout_ms = 500;
  int record_timeout_ms = 100;
};

class BirdTracker final : public Tracker {
 public:
  BirdTracker(hal::SerialPort& port, const hal::Clock& clock, BirdConfig config = {});

  core::Status open() override;
  core::Status start() override;
  core::Result<std::size_t> read(std::span<core::ToolSample> out) override;
  void stop() override;
  std::string_view protocol() const override { return "minibird"; }

  double full_scale_mm(int bird) const { return full_scale_mm_[static_cast<std::size_t>(bird)]; }
  const std::array<std::uint8_t, 2>& revision() const { return revision_; }

 private:
  core::Status write(std::initializer_list<std::uint8_t> bytes);
  core::Status examine(int address, std::uint8_t parameter, std::span<std::uint8_t> reply);
  void prefix(int address, std::vector<std::uint8_t>& out) const;

  hal::SerialPort& port_;
  const hal::Clock& clock_;
  BirdConfig cfg_;
  bird::RecordFramer framer_;
  std::array<double, 16> full_scale_mm_{};
  std::array<std::uint32_t, 16> records_{};
  std::array<std::uint8_t, 2> revision_{};
  std::array<std::uint8_t, 1024> rx_{};
  bool tracking_ = false;
};

}  // namespace lapnav::emtracker
