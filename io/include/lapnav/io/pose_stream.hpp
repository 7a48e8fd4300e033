#pragma once
// Pose stream: the `lapnav track` output (docs/formats.md); t_ns is the sample time
// (t_sample_ns: when the device measured, on the host clock). CSV columns
//   t_ns,tool,status,x_mm,y_mm,z_mm,qw,qx,qy,qz,quality,frame
// with pose fields empty unless status is ok or partial, quality empty where the device
// reports none; or the same keys as one JSON object per line (null for empty fields).
// Quaternions are printed with w >= 0. Formats into a fixed buffer: no heap per sample.
#include <cstdio>
#include <span>
#include <string_view>

#include "lapnav/core/result.hpp"
#include "lapnav/core/tool_sample.hpp"
#include "lapnav/io/csv_reader.hpp"

namespace lapnav::io {

enum class PoseStreamFormat { csv, jsonl };

// One row (no line end) into `out`, cut to fit; returns its length.
std::size_t format_pose_row(const core::ToolSample& s, PoseStreamFormat format, std::span<char> out);

class PoseStreamWriter {
 public:
  PoseStreamWriter(std::FILE* out, PoseStreamFormat format) : out_(out), format_(format) {}
  void write_header();
  void write(const core::ToolSample& s);

 private:
  std::FILE* out_;
  PoseStreamFormat format_;
};

inline constexpr std::string_view kPoseStreamCsvHeader = "t_ns,tool,status,x_mm,y_mm,z_mm,qw,qx,qy,qz,quality,frame";

// Reading it back (`lapnav filter`, the calibrations): the stream opened with its header
// checked, then one row per call of CsvReader::next. A row with a pose status must carry a
// position or an orientation (both, or neither, of its three or four numbers); numbers must be
// finite and the quaternion unit to the six printed decimals. t_ns goes to t_sample_ns.
core::Result<CsvReader> open_pose_stream(const std::string& path);
core::Result<core::ToolSample> read_pose_stream_row(const CsvReader& row);

}  // namespace lapnav::io
