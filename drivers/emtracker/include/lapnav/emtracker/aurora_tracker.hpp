#pragma once
// NDI Aurora session over a serial port (Combined API). The canonical host sequence of
// docs/protocols.md §1.14: probe INIT at 9600 (serial break + RESET if it fails), VER, COMM to
// the working rate, free stale handles (PHSR 01 / PHF), initialise every handle until none is
// left (PHSR 02 / PINIT, repeated so a splitter's second channel appears), enable (PHSR 03 /
// PHINF / PENA with the priority from the tool type), TSTART, poll BX (or TX) with reply
// option 0x0801, TSTOP and COMM back to 9600 on close.
#include <cstdint>
#include <string>
#include <vector>

#include "lapnav/core/time/clock_alignment.hpp"
#include "lapnav/emtracker/ndi_codec.hpp"
#include "lapnav/emtracker/poll_schedule.hpp"
#include "lapnav/emtracker/tracker.hpp"
#include "lapnav/hal/clock.hpp"

namespace lapnav::emtracker {

struct AuroraConfig {
  int baud = 115200;
  bool hardware_flow_control = false;
  bool use_bx = true;  // BX (binary) or TX (ASCII); some firmware needs TX (docs/protocols.md §4.1 item 5)
  std::uint16_t reply_option = 0x0801;  // transforms + out-of-volume tools still reported
  int probe_timeout_ms = 1000;          // first INIT at 9600
  int reset_timeout_ms = 10000;         // serial break until RESET
  int init_timeout_ms = 5000;           // INIT and PINIT can take seconds
  int command_timeout_ms = 1000;
  int tracking_timeout_ms = 100;  // one BX/TX reply while tracking (docs/protocols.md §1.9), plus its wire time
  int comm_settle_ms = 100;       // after COMM's OKAY, before reprogramming the host
  double frame_rate_hz = 40.0;    // the frame counter's rate: samples are dated by it (docs/protocols.md §4.1 item 15)
};

// NDI COMM baud code (docs/protocols.md §1.6), or -1 when the Aurora has none for the rate.
int ndi_baud_code(int baud);

class AuroraTracker final : public Tracker {
 public:
  AuroraTracker(hal::SerialPort& port, const hal::Clock& clock, AuroraConfig config = {});

  core::Status open() override;
  core::Status start() override;
  core::Result<std::size_t> read(std::span<core::ToolSample> out) override;
  void stop() override;
  std::string_view protocol() const override { return "aurora"; }

  const std::string& firmware() const { return firmware_; }
  const std::vector<std::uint8_t>& enabled_handles() const { return enabled_handles_; }
  // Frame numbers to host time (t_sample_ns of every sample).
  const core::ClockAlignment& device_clock() const { return device_clock_; }
  // How often to poll: 9 % faster than the frame rate, so that the polls fall at every phase
  // of a frame in turn (0.91 is no simple fraction: the phases fill the frame finely) and the
  // device clock's lower hull finds the frames' start. Polled at the frame rate, the phase
  // stays where the first poll fell and every sample is dated late by it, up to a frame. A
  // repeated frame is skipped (counted as a duplicate) and polled again at once (the schedule
  // below). Polled 2 % slower than the frames instead, no poll repeats, but the frame in 50
  // never read leaves a 50 ms gap, and the overlay's worst error with it.
  std::int64_t poll_period_ns() const { return static_cast<std::int64_t>(0.91e9 / cfg_.frame_rate_hz); }
  // A poll that repeats its frame began less than one frame less one period before the next.
  PollSchedule poll_schedule() const {
    return {poll_period_ns(), static_cast<std::int64_t>(1e9 / cfg_.frame_rate_hz) - poll_period_ns()};
  }

 private:
  struct RawReply {
    bool binary = false;
    std::span<const std::uint8_t> bytes;  // valid until the next read
  };
  core::Result<RawReply> read_reply(int timeout_ms);
  core::Status send(std::string_view wire);
  // Sends NAME:params and returns the payload of a CRC-checked, non-ERROR reply.
  core::Result<std::string> transact(std::string_view name, std::string_view params, int timeout_ms);
  core::Status initialise();
  core::Status change_baud();
  core::Status setup_handles();
  std::size_t to_samples(std::int64_t t_ns, const core::ClockMapping& sampled, std::span<core::ToolSample> out);

  hal::SerialPort& port_;
  const hal::Clock& clock_;
  AuroraConfig cfg_;
  ndi::ReplyFramer framer_;
  std::string poll_command_;
  ndi::TrackingReply reply_{};
  std::string firmware_;
  std::vector<std::uint8_t> enabled_handles_;
  bool tracking_ = false;
  bool resetup_ = false;
  bool have_frame_ = false;
  std::uint32_t last_frame_ = 0;
  core::TickUnwrapper frame_ticks_;
  core::ClockAlignment device_clock_;
};

}  // namespace lapnav::emtracker
