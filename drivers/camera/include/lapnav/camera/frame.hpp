#pragma once
// One captured video frame, as every camera backend hands it on (docs/architecture.md "The real-time
// loop": DQBUF -> Frame{t_capture_ns, seq, buffer}). It points into the driver's mapped
// buffer, valid until it is released: nothing is copied on the capture path.
#include <cstdint>
#include <span>
#include <string>

namespace lapnav::camera {

enum class FieldOrder : std::uint8_t { progressive, interlaced, top_first, bottom_first, other };

struct Frame {
  std::int64_t t_capture_ns = 0;   // CLOCK_MONOTONIC at the start of the frame's exposure/readout
  std::int64_t t_dequeued_ns = 0;  // when the driver handed it over
  std::uint32_t sequence = 0;      // the device's frame counter; gaps are lost frames
  std::uint32_t buffer = 0;        // which driver buffer (for release)
  std::uint32_t fourcc = 0, width = 0, height = 0, bytesperline = 0;
  FieldOrder field = FieldOrder::progressive;
  std::span<const std::uint8_t> data;
};

struct CaptureCounters {
  std::uint64_t frames = 0;         // frames handed over
  std::uint64_t dropped = 0;        // sequence numbers skipped (the device had no buffer, or lost it)
  std::uint64_t timeouts = 0;       // no frame within the poll timeout
  std::uint64_t device_losses = 0;  // ENODEV/EIO: unplugged, powered off
  std::uint64_t reconnects = 0;
};

// "YUYV" from V4L2's little-endian four-character code, and back (empty when not four chars).
std::string fourcc_name(std::uint32_t fourcc);
std::uint32_t fourcc_from_name(const std::string& name);

}  // namespace lapnav::camera
