// libFuzzer: the text formats an engineer types or hands over: fault specs and IGSTK serial
// captures (through a real file, a memfd). Nothing may crash; a parsed spec is in range.
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <string>
#include <string_view>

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
  const int fd = memfd_create("capture", 0);
  if (fd < 0) return 0;
  if (write(fd, data, size) == static_cast<ssize_t>(size)) {
    const std::string path = "/proc/self/fd/" + std::to_string(fd);
    for (auto enc : {lapnav::io::CaptureEncoding::escaped, lapnav::io::CaptureEncoding::raw}) {
      if (auto cap = lapnav::io::read_serial_capture(path, enc)) {
        for (const auto& ex : cap.value().exchanges) (void)ex.reply();
      }
    }
  }
  close(fd);
  return 0;
}
