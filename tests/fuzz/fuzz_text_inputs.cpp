// libFuzzer: the text formats an engineer types or hands over: fault specs, pose-stream rows,
// IGSTK serial captures and PLUS sequence files (through a real file, a memfd). Nothing may
// crash; what parses is in range (a spec's rates, a row's finite unit pose, a rigid transform).
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <string>
#include <string_view>

#include <cmath>

#include "lapnav/io/plus_sequence.hpp"
#include "lapnav/io/pose_stream.hpp"
#include "lapnav/io/serial_capture.hpp"
#include "lapnav/sim/faults.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  if (auto f = lapnav::sim::parse_fault_spec(text)) {
    const auto& s = f.value();
    for (double r : {s.crc, s.garbage, s.drop, s.late, s.error})
      if (!(r >= 0 && r <= 1)) __builtin_trap();
    (void)lapnav::sim::check_bird_faults(s);
  }
  if (auto row = lapnav::io::parse_pose_stream_row(text)) {
    const auto& r = row.value();
    if (!r.position_mm.allFinite() || std::abs(r.orientation.norm() - 1) > 1e-12) __builtin_trap();
  }
  const int fd = memfd_create("capture", 0);
  if (fd < 0) return 0;
  if (write(fd, data, size) == static_cast<ssize_t>(size)) {
    const std::string path = "/proc/self/fd/" + std::to_string(fd);
    for (auto enc : {lapnav::io::CaptureEncoding::escaped, lapnav::io::CaptureEncoding::raw}) {
      if (auto cap = lapnav::io::read_serial_capture(path, enc)) {
        for (const auto& ex : cap.value().exchanges) (void)ex.reply();
      }
    }
    if (auto seq = lapnav::io::read_plus_sequence(path)) {
      for (const auto& frame : seq.value().frames)
        for (const auto& [name, t] : frame.transforms)
          if (!t.pose.is_finite() || std::abs(t.pose.rotation.norm() - 1) > 1e-9) __builtin_trap();
    }
  }
  close(fd);
  return 0;
}
