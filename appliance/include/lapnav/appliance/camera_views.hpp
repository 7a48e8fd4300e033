#pragma once
// Where `lapnav calibrate camera` gets its views of the pattern: a folder of images, or live
// from a capture device, where a guide (core::calib::ViewGuide) takes the frames in which the
// pattern is held still and adds something, and tells the technician what to do next.
#include <string>
#include <vector>

#include "lapnav/core/calib/camera_calibration.hpp"
#include "lapnav/core/calib/pattern.hpp"

namespace lapnav::appliance {

struct CollectedViews {
  std::vector<core::calib::TargetView> views;
  std::uint32_t width = 0, height = 0;
};

core::Result<CollectedViews> views_from_images(const std::string& dir, const core::calib::Pattern& pattern,
                                               double max_blur);

struct LiveOptions {
  std::string device, format = "YUYV", size = "720x576";
  std::string save_dir;  // the views taken, as PNGs
  std::string preview;   // the guidance picture (guidance_image.hpp), kept up to date at 2 Hz
  std::size_t views = 15;
  double fps = 25, timeout_s = 300, max_blur = 0.25;
};
core::Result<CollectedViews> views_from_device(const LiveOptions& options, const core::calib::Pattern& pattern);

}  // namespace lapnav::appliance
