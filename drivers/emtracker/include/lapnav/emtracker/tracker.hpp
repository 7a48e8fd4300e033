#pragma once
// The tracker interface every EM driver implements: open (port + handshake + tools),
// start (tracking mode), read (one frame's samples), stop (back to idle, port closed).
#include <cstdint>
#include <span>
#include <string_view>

#include "lapnav/core/result.hpp"
#include "lapnav/core/tool_sample.hpp"
#include "lapnav/hal/serial_port.hpp"

namespace lapnav::emtracker {

// Link health counters, per cause (docs/architecture.md "Conventions": health is written once, not per driver).
struct LinkCounters {
  std::uint64_t samples = 0;        // samples emitted (all statuses)
  std::uint64_t replies = 0;        // replies/records that decoded and verified
  std::uint64_t crc_errors = 0;     // ASCII or BX CRC mismatch
  std::uint64_t malformed = 0;      // CRC fine (or none) but content not the format
  std::uint64_t resyncs = 0;        // bytes thrown away to find the next reply/record start
  std::uint64_t timeouts = 0;       // a reply that did not come in time
  std::uint64_t device_errors = 0;  // ERRORxx replies
  std::uint64_t duplicates = 0;     // frames not newer than the last one (not emitted)
  std::uint64_t link_losses = 0;    // the port failed (cable pull, device gone)
  std::uint64_t reconnects = 0;     // successful re-opens after a link loss
  std::uint64_t clock_suspect = 0;  // samples whose arrival disagreed with the device clock model
};

class Tracker {
 public:
  virtual ~Tracker() = default;
  virtual core::Status open() = 0;
  virtual core::Status start() = 0;
  // Samples of the newest frame not yet returned (0 when there is none yet). An error of
  // kind port_io means the link is gone; timeout/protocol errors are single bad replies.
  virtual core::Result<std::size_t> read(std::span<core::ToolSample> out) = 0;
  virtual void stop() = 0;
  virtual std::string_view protocol() const = 0;

  const LinkCounters& counters() const { return counters_; }
  LinkCounters& counters() { return counters_; }

 protected:
  LinkCounters counters_;
};

// Opens a serial port and turns the OS's answer into one sentence a technician can act on
// (the failures users of peer systems report first: permissions, wrong port, busy, unsupported baud).
core::Status open_serial_port(hal::SerialPort& port, const hal::SerialSettings& settings);
// Maps a read/write failure on an open port.
core::Error port_io_error(const hal::SerialPort& port, std::error_code ec);

// Maximum tools any driver reports per frame (NDI handles, FBB birds).
inline constexpr std::size_t kMaxToolsPerFrame = 16;

}  // namespace lapnav::emtracker
