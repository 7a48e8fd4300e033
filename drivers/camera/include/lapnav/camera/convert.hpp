#pragma once
// Reference conversion of a captured frame to RGB24 on the CPU (OpenCV's cvtColor: ITU-R
// BT.601 limited range for the YUV formats; imdecode for MJPEG), for tests and recording. The renderer converts
// on the GPU and is checked against this.
#include <span>

#include "lapnav/camera/frame.hpp"
#include "lapnav/core/result.hpp"

namespace lapnav::camera {

// `rgb` must hold width * height * 3 bytes.
core::Status convert_to_rgb(const Frame& frame, std::span<std::uint8_t> rgb);

}  // namespace lapnav::camera
