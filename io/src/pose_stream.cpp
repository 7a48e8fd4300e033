#include "lapnav/io/pose_stream.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

namespace lapnav::io {

void PoseStreamWriter::write_header() {
  if (format_ == PoseStreamFormat::csv) std::fprintf(out_, "%s\n", kPoseStreamCsvHeader.data());
}

void PoseStreamWriter::write(const core::ToolSample& s) {
  std::array<char, 512> row;
  const std::size_t n = format_pose_row(s, format_, row);
  std::fprintf(out_, "%.*s\n", static_cast<int>(n), row.data());
}

std::size_t format_pose_row(const core::ToolSample& s, PoseStreamFormat format, std::span<char> out) {
  const bool pose = s.has_pose() || s.status == core::ToolStatus::rejected;
  Eigen::Quaterniond q = s.orientation;
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const char* empty = format == PoseStreamFormat::csv ? "" : "null";
  std::array<std::array<char, 24>, 8> f{};
  auto num = [&](std::size_t i, bool present, double v, const char* fmt) {
    if (present) {
      std::snprintf(f[i].data(), f[i].size(), fmt, v);
    } else {
      std::snprintf(f[i].data(), f[i].size(), "%s", empty);
    }
  };
  const bool pos = pose && s.has_position;
  const bool rot = pose && s.has_orientation;
  num(0, pos, s.position_mm.x(), "%.3f");
  num(1, pos, s.position_mm.y(), "%.3f");
  num(2, pos, s.position_mm.z(), "%.3f");
  num(3, rot, q.w(), "%.6f");
  num(4, rot, q.x(), "%.6f");
  num(5, rot, q.y(), "%.6f");
  num(6, rot, q.z(), "%.6f");
  num(7, s.quality.has_value(), s.quality.value_or(0.0), "%.4f");
  const std::string_view status = core::to_string(s.status);
  int n = 0;
  if (format == PoseStreamFormat::csv) {
    n = std::snprintf(out.data(), out.size(), "%lld,%s,%.*s,%s,%s,%s,%s,%s,%s,%s,%s,%u",
                      static_cast<long long>(s.t_sample_ns), s.tool.data(), static_cast<int>(status.size()),
                      status.data(), f[0].data(), f[1].data(), f[2].data(), f[3].data(), f[4].data(), f[5].data(),
                      f[6].data(), f[7].data(), s.device_frame);
  } else {
    n = std::snprintf(out.data(), out.size(),
                      "{\"t_ns\":%lld,\"tool\":\"%s\",\"status\":\"%.*s\",\"x_mm\":%s,\"y_mm\":%s,\"z_mm\":%s,"
                      "\"qw\":%s,\"qx\":%s,\"qy\":%s,\"qz\":%s,\"quality\":%s,\"frame\":%u}",
                      static_cast<long long>(s.t_sample_ns), s.tool.data(), static_cast<int>(status.size()),
                      status.data(), f[0].data(), f[1].data(), f[2].data(), f[3].data(), f[4].data(), f[5].data(),
                      f[6].data(), f[7].data(), s.device_frame);
  }
  return n < 0 ? 0 : std::min(static_cast<std::size_t>(n), out.size() - 1);
}

namespace {

enum Column : std::size_t { t_ns, tool, status, x_mm, y_mm, z_mm, qw, qx, qy, qz, quality, frame };

// Columns [first, first + n): all empty (false), all finite numbers (true), or an error.
core::Result<bool> numbers(const CsvReader& row, std::size_t first, std::size_t n, double* out) {
  std::size_t empty = 0;
  for (std::size_t i = first; i < first + n; ++i) empty += row.empty(i);
  if (empty == n) return false;
  for (std::size_t i = first; i < first + n; ++i) {
    if (row.empty(i)) return row.error(i, "missing while the others of its group are given");
    auto v = row.number(i);
    if (!v) return v.error();
    out[i - first] = v.value();
  }
  return true;
}

}  // namespace

core::Result<CsvReader> open_pose_stream(const std::string& path) {
  std::vector<std::string> columns;
  std::string_view header = kPoseStreamCsvHeader;
  for (std::size_t comma; (comma = header.find(',')) != std::string_view::npos; header.remove_prefix(comma + 1))
    columns.emplace_back(header.substr(0, comma));
  columns.emplace_back(header);
  return CsvReader::open(path, std::move(columns));
}

core::Result<core::ToolSample> read_pose_stream_row(const CsvReader& row) {
  core::ToolSample s;
  const auto t = row.integer(t_ns);
  if (!t) return row.error(t_ns, "expected integer nanoseconds", true);
  s.t_sample_ns = s.t_receive_ns = t.value();
  if (row.empty(tool) || row.field(tool).size() >= s.tool.size())
    return row.error(tool, "expected a tool name of 1 to 11 characters", true);
  s.set_tool_name(row.field(tool));
  const auto parsed_status = core::tool_status_from_string(row.field(status));
  if (!parsed_status)
    return row.error(status, "expected ok, missing, disabled, out_of_volume, partial or rejected", true);
  s.status = *parsed_status;
  double p[3], q[4];
  auto pos = numbers(row, x_mm, 3, p);
  if (!pos) return pos.error();
  auto rot = numbers(row, qw, 4, q);
  if (!rot) return rot.error();
  // A rejected row may come without a pose (a sample the filter could not place at all).
  const bool carries_pose = s.has_pose() || s.status == core::ToolStatus::rejected;
  if (s.has_pose() && !pos.value() && !rot.value())
    return row.error(status, "a pose status needs a position or an orientation", true);
  if (!carries_pose && (pos.value() || rot.value()))
    return row.error(status, "a status without a pose must leave the pose columns empty", true);
  s.has_position = pos.value();
  s.has_orientation = rot.value();
  if (s.has_position) s.position_mm = {p[0], p[1], p[2]};
  if (s.has_orientation) {
    s.orientation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
    const double norm = s.orientation.norm();
    if (std::abs(norm - 1.0) > 1e-5)  // six printed decimals: |q| within ~4e-6 of 1
      return row.error(qw, "expected a unit quaternion (|q| = " + std::to_string(norm) + ")", true);
    s.orientation.normalize();
  }
  if (!row.empty(quality)) {
    const auto v = row.number(quality);
    if (!v || v.value() < 0) return row.error(quality, "expected empty or a number >= 0", true);
    s.quality = v.value();
  }
  const auto device_frame = row.unsigned_integer(frame);
  if (!device_frame) return row.error(frame, "expected an unsigned frame number", true);
  s.device_frame = device_frame.value();
  return s;
}

}  // namespace lapnav::io
