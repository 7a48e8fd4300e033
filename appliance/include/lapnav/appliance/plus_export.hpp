#pragma once
// `lapnav record export --plus` (docs/recording.md "Commands"): a recording as a PLUS sequence
// file (.igs.mha MetaImage or .seq.nrrd NRRD, the layouts of PLUS's own files), which 3D
// Slicer's Sequences module and PLUS's tools load: the video frames, converted to RGB,
// as the image, and for each frame each tool's pose as `<Tool>ToTracker` with its status,
// `Timestamp` (the capture time), `UnfilteredTimestamp` (when the driver gave the frame) and
// `FrameNumber` (the device's counter). The poses are the loop's: the recorded samples through
// the recorded filter settings, each frame's pose taken as the loop takes it, at its capture
// time plus the temporal offset, from the samples that had arrived when it was drawn.
#include <cstdint>
#include <string>

#include "lapnav/core/result.hpp"

namespace lapnav::appliance {

struct PlusExport {
  std::uint64_t frames = 0, tools = 0;
};

core::Result<PlusExport> export_plus(const std::string& recording, const std::string& out_path);

// PLUS's name for a tracker's tool: "0A" is "Tool0A", "bird1" "Bird1".
std::string plus_tool_name(const std::string& tool);

}  // namespace lapnav::appliance
