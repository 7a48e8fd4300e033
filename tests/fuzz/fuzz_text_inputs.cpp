// libFuzzer: the text formats an engineer types or hands over: fault specs, calibration
// patterns, and (through a real file, a memfd) pose-stream rows, IGSTK serial captures, PLUS
// sequence files, fiducial lists and camera calibration files. Nothing may crash; what parses
// is in range (a spec's rates, a pattern's sizes, a row's finite unit pose, a rigid transform,
// finite fiducials, a camera with positive focal lengths).
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <string>
#include <string_view>

#include <cmath>

#include "lapnav/core/calib/pattern.hpp"
#include "lapnav/io/camera_file.hpp"
#include "lapnav/io/fiducial_file.hpp"
#include "lapnav/io/plus_sequence.hpp"
#include "lapnav/io/pose_stream.hpp"
#include "lapnav/io/serial_capture.hpp"
#include "lapnav/sim/faults.hpp"

namespace {

// The input as the rows of a pose stream, behind its header: every row read must be a finite
// unit pose.
void check_pose_stream(std::string_view rows) {
  const int fd = memfd_create("pose_stream", 0);
  if (fd < 0) return;
  std::string text(lapnav::io::kPoseStreamCsvHeader);
  text.append("\n").append(rows);
  if (write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size())) {
    if (auto stream = lapnav::io::open_pose_stream("/proc/self/fd/" + std::to_string(fd))) {
      auto& reader = stream.value();
      for (auto more = reader.next(); !more || more.value(); more = reader.next()) {
        if (!more) continue;
        if (auto row = lapnav::io::read_pose_stream_row(reader)) {
          const auto& r = row.value();
          if (!r.position_mm.allFinite() || std::abs(r.orientation.norm() - 1) > 1e-12) __builtin_trap();
        }
      }
    }
  }
  close(fd);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  if (auto f = lapnav::sim::parse_fault_spec(text)) {
    const auto& s = f.value();
    for (double r : {s.crc, s.garbage, s.drop, s.late, s.error})
      if (!(r >= 0 && r <= 1)) __builtin_trap();
    (void)lapnav::sim::check_bird_faults(s);
  }
  if (auto p = lapnav::core::calib::parse_pattern(std::string(text))) {
    const auto& q = p.value();
    if (q.cols < 2 || q.rows < 2 || q.cols > 100 || q.rows > 100 || !(q.spacing_mm > 0) || !std::isfinite(q.spacing_mm))
      __builtin_trap();
    if (q.kind == lapnav::core::calib::PatternKind::charuco && !(q.marker_mm > 0 && q.marker_mm < q.spacing_mm))
      __builtin_trap();
  }
  check_pose_stream(text);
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
    if (auto fiducials = lapnav::io::read_fiducials(path)) {
      if (fiducials.value().empty()) __builtin_trap();
      for (const auto& f : fiducials.value())
        if (!f.position_mm.allFinite()) __builtin_trap();
    }
    if (auto camera = lapnav::io::read_camera_model(path)) {
      const auto& c = camera.value();
      if (!(c.fx > 0) || !(c.fy > 0) || !std::isfinite(c.fx + c.fy + c.cx + c.cy + c.k1 + c.k2 + c.k3 + c.p1 + c.p2) ||
          c.width == 0)
        __builtin_trap();
    }
  }
  close(fd);
  return 0;
}
