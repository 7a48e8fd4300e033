#pragma once
// `lapnav record export --csv` (docs/recording.md "Commands"): a recording's tracker samples as
// the pose stream `lapnav track` writes (tracker.csv, every tool in the order the samples were
// recorded) and its video frames as the capture's frames.csv, into a new folder. Reads a
// recording cut short up to its damage.
#include <cstdint>
#include <string>

#include "lapnav/core/result.hpp"

namespace lapnav::record {

struct CsvExport {
  std::uint64_t samples = 0, frames = 0;
};

core::Result<CsvExport> export_csv(const std::string& recording, const std::string& out_dir);

}  // namespace lapnav::record
