#pragma once
// Reader for PLUS tracked-sequence metafiles (*.igs.mha, docs/formats.md "PLUS sequence files"): a
// MetaImage text header with per-frame fields
//   Seq_FrameNNNN_<From>To<To>Transform = 16 numbers (row-major 4x4, mm)
//   Seq_FrameNNNN_<From>To<To>TransformStatus = OK | INVALID
//   Seq_FrameNNNN_Timestamp | UnfilteredTimestamp = seconds;  Seq_FrameNNNN_FrameNumber = integer
// up to "ElementDataFile = LOCAL", after which pixel data (ignored here) follows.
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/core/result.hpp"

namespace lapnav::io {

struct PlusTransform {
  core::Pose pose;    // T_to_from of "<From>To<To>Transform"
  bool valid = true;  // TransformStatus OK
};

struct PlusFrame {
  std::optional<double> timestamp_s, unfiltered_timestamp_s;
  std::optional<std::int64_t> frame_number;
  std::map<std::string, PlusTransform> transforms;  // by name, e.g. "StylusToTracker"
};

struct PlusSequence {
  std::vector<PlusFrame> frames;
};

core::Result<PlusSequence> read_plus_sequence(const std::filesystem::path& path);

}  // namespace lapnav::io
