#pragma once
// The live calibration's guidance as a picture: the frame, the parts of the image
// the views taken cover (tinted), the features found in this frame (green when the view was
// taken, yellow when held still but like one taken, red while moving), and the guide's
// sentence in a banner. `lapnav calibrate camera --preview FILE` keeps FILE up to date for a
// monitor until the renderer draws this on the unit's screen.
#include <opencv2/core/mat.hpp>

#include <optional>
#include <string>

#include "lapnav/core/calib/view_guide.hpp"

namespace lapnav::appliance {

// `rgb` is the frame (8-bit, 3 channels, RGB order); drawn on in place.
void draw_guidance(cv::Mat& rgb, const std::optional<core::calib::Detection>& detection,
                   const core::calib::GuideStep& step, const core::calib::ViewGuide& guide);

// Writes the picture to `path` through a temporary file and a rename, so a viewer never reads
// half a file.
core::Status write_guidance(const std::string& path, const cv::Mat& rgb);

}  // namespace lapnav::appliance
