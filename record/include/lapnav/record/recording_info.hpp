#pragma once
// What `lapnav record info` and `check` report of a recording (docs/recording.md "Commands"):
// its streams, their counts and times, the video's sequence gaps, the recorder's drops and the
// damage the reader found. Read from a recording cut short as well as from a whole one.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "lapnav/core/result.hpp"
#include "lapnav/io/mcap.hpp"

namespace lapnav::record {

// Each tracked tool's samples are a stream of their own under this prefix.
inline constexpr const char* kTrackerTopicPrefix = "/tracker/";

struct StreamInfo {
  std::string schema;
  std::uint64_t count = 0;
  std::int64_t first_t_ns = 0, last_t_ns = 0;
};

struct RecordingInfo {
  std::string path;                                // the MCAP file
  std::map<std::string, StreamInfo> streams;       // by topic
  std::uint64_t video_frames = 0, video_gaps = 0;  // gaps: frames the device's counter skipped
  std::uint64_t tracker_samples = 0;
  std::uint64_t dropped = 0;  // messages the recorder could not queue
  std::vector<std::string> attachments;
  io::McapReadReport report;
  double duration_s() const;
};

// `where` is a recording's folder or its MCAP file.
std::string recording_file(const std::string& where);
core::Result<RecordingInfo> read_recording_info(const std::string& where);

}  // namespace lapnav::record
