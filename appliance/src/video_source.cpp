#include "lapnav/appliance/video_source.hpp"

#include <cstdlib>
#include <map>

#include "lapnav/camera/v4l2_capture.hpp"
#ifdef LAPNAV_HAVE_LIBCAMERA
#include "lapnav/camera/libcamera_capture.hpp"
#endif
#include "lapnav/core/calib/charuco.hpp"
#include "lapnav/sim/calibration_target.hpp"
#include "lapnav/sim/sim_capture_card.hpp"
#include "lapnav/sim/test_pattern.hpp"

namespace lapnav::appliance {
namespace {

core::Error refuse(const std::string& spec, const std::string& why) {
  return core::invalid("--device " + spec + ": " + why);
}

// A simulated target's motion from `hold_ms=N&move_ms=N&seed=N` (each optional).
core::Result<sim::HandheldMotion> parse_motion(const std::string& spec, const std::string& query) {
  sim::HandheldMotion m;
  std::size_t at = 0;
  while (at <= query.size()) {
    const std::size_t amp = std::min(query.find('&', at), query.size());
    const std::string item = query.substr(at, amp - at), key = item.substr(0, item.find('='));
    const std::string value = item.find('=') == std::string::npos ? "" : item.substr(item.find('=') + 1);
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    if (value.empty() || *end != '\0' || !(v > 0) || v > 1e6)
      return refuse(spec, "'" + item + "': expected hold_ms, move_ms or seed with a positive number");
    if (key == "hold_ms")
      m.hold_s = v * 1e-3;
    else if (key == "move_ms")
      m.move_s = v * 1e-3;
    else if (key == "seed")
      m.seed = static_cast<unsigned>(v);
    else
      return refuse(spec, "unknown parameter '" + key + "' (hold_ms, move_ms, seed)");
    at = amp + 1;
  }
  return m;
}

core::Result<std::unique_ptr<hal::VideoDevice>> make_device(const std::string& spec, const hal::Clock& clock) {
  const auto card = [&clock](sim::FramePainter painter) {
    return std::unique_ptr<hal::VideoDevice>(
        std::make_unique<sim::SimCaptureCard>(clock, sim::SimCaptureConfig{}, std::move(painter)));
  };
  if (spec == "sim" || spec == "sim:pattern") return card(sim::test_pattern_painter());
  if (spec.rfind("sim:", 0) != 0) return std::unique_ptr<hal::VideoDevice>(std::make_unique<hal::LinuxVideoDevice>());
  const std::size_t q = spec.find('?');
  const std::string name = spec.substr(4, q == std::string::npos ? std::string::npos : q - 4);
  std::optional<sim::CalibrationTarget> target;
  if (name == "chessboard") target = sim::default_sim_chessboard();
  if (name == "circles") target = sim::default_sim_circle_grid();
  if (name == "charuco" && core::calib::charuco_available()) target = sim::default_sim_charuco();
  if (!target)
    return refuse(spec, std::string("the simulated card offers sim:pattern, sim:chessboard, sim:circles") +
                            (core::calib::charuco_available() ? " and sim:charuco"
                                                              : " (and sim:charuco in a build with OpenCV's aruco)"));
  // Before a PAL laparoscope-like lens, scaled to the size asked for.
  const core::CameraModel lens = sim::default_sim_camera(720, 576);
  if (q == std::string::npos) return card(sim::target_painter(*target, lens));
  auto motion = parse_motion(spec, spec.substr(q + 1));
  if (!motion) return motion.error();
  return card(sim::handheld_target_painter(*target, lens, motion.value()));
}

bool is_libcamera(const std::string& spec) { return spec == "libcamera" || spec.rfind("libcamera:", 0) == 0; }

}  // namespace

core::Result<VideoSource> make_video_source(const std::string& spec, const hal::Clock& clock) {
  VideoSource s;
  if (is_libcamera(spec)) {
#ifdef LAPNAV_HAVE_LIBCAMERA
    s.capture = std::make_unique<camera::LibcameraCapture>(clock, spec);
    return s;
#else
    return core::Error{core::ErrorKind::unsupported,
                       "--device " + spec + ": this build has no libcamera backend (libcamera-dev was not found)"};
#endif
  }
  auto dev = make_device(spec, clock);
  if (!dev) return dev.error();
  s.device = std::move(dev.value());
  s.capture = std::make_unique<camera::V4l2Capture>(*s.device, clock, spec);
  return s;
}

}  // namespace lapnav::appliance
