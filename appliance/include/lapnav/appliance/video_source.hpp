#pragma once
// A --device value's video: the kernel's device through V4L2, a libcamera camera, or the
// simulated capture card showing
//   sim:pattern                        the test pattern
//   sim:chessboard, sim:circles, sim:charuco   a calibration target held still
//   sim:chessboard?hold_ms=1200&move_ms=400&seed=1   the target held by hand: still, then
//                                      moved to a new random pose, again and again (live calibration)
#include <memory>
#include <string>

#include "lapnav/camera/frame_source.hpp"
#include "lapnav/core/result.hpp"
#include "lapnav/hal/clock.hpp"
#include "lapnav/hal/video_device.hpp"

namespace lapnav::appliance {

inline constexpr const char* kVideoDeviceHelp =
    "/dev/videoN, libcamera[:ID], sim:pattern, or a simulated target "
    "sim:chessboard|circles|charuco[?hold_ms=N&move_ms=N&seed=N]";

struct VideoSource {
  std::unique_ptr<hal::VideoDevice> device;  // V4L2 only
  std::unique_ptr<camera::FrameSource> capture;
};

// Its frames are timed on `clock` (a simulated card's too).
core::Result<VideoSource> make_video_source(const std::string& spec, const hal::Clock& clock = hal::monotonic_clock());

}  // namespace lapnav::appliance
