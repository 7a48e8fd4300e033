#include "lapnav/io/pose_stream.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <string>

namespace lapnav::io {

void PoseStreamWriter::write_header() {
  if (format_ == PoseStreamFormat::csv) std::fprintf(out_, "%s\n", kPoseStreamCsvHeader.data());
}

void PoseStreamWriter::write(const core::ToolSample& s) {
  const bool pose = s.has_pose() || s.status == core::ToolStatus::rejected;
  Eigen::Quaterniond q = s.orientation;
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const char* empty = format_ == PoseStreamFormat::csv ? "" : "null";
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
  if (format_ == PoseStreamFormat::csv) {
    std::fprintf(out_, "%lld,%s,%.*s,%s,%s,%s,%s,%s,%s,%s,%s,%u\n", static_cast<long long>(s.t_sample_ns),
                 s.tool.data(), static_cast<int>(status.size()), status.data(), f[0].data(), f[1].data(),
                 f[2].data(), f[3].data(), f[4].data(), f[5].data(), f[6].data(), f[7].data(), s.device_frame);
  } else {
    std::fprintf(out_,
                 "{\"t_ns\":%lld,\"tool\":\"%s\",\"status\":\"%.*s\",\"x_mm\":%s,\"y_mm\":%s,\"z_mm\":%s,"
                 "\"qw\":%s,\"qx\":%s,\"qy\":%s,\"qz\":%s,\"quality\":%s,\"frame\":%u}\n",
                 static_cast<long long>(s.t_sample_ns), s.tool.data(), static_cast<int>(status.size()),
                 status.data(), f[0].data(), f[1].data(), f[2].data(), f[3].data(), f[4].data(), f[5].data(),
                 f[6].data(), f[7].data(), s.device_frame);
  }
}

namespace {

constexpr std::array<std::string_view, 12> kColumns = {"t_ns", "tool", "status", "x_mm", "y_mm", "z_mm",
                                                       "qw",   "qx",   "qy",     "qz",   "quality", "frame"};

core::Error column_error(std::size_t column, const std::string& what, std::string_view got) {
  std::string m = "column '";
  m += kColumns[column];
  m += "': ";
  m += what;
  m += ", got '";
  m += got;
  m += "'";
  return {core::ErrorKind::invalid_argument, std::move(m)};
}

std::string_view strip_cr(std::string_view line) {
  return !line.empty() && line.back() == '\r' ? line.substr(0, line.size() - 1) : line;
}

template <class T>
bool parse_number(std::string_view text, T& out) {
  const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  return ec == std::errc() && p == text.data() + text.size();
}

// Fields [first, first + n): all empty (false), all finite numbers (true), or an error.
core::Result<bool> numbers(const std::array<std::string_view, 12>& f, std::size_t first, std::size_t n, double* out) {
  std::size_t empty = 0;
  for (std::size_t i = first; i < first + n; ++i) empty += f[i].empty();
  if (empty == n) return false;
  for (std::size_t i = first; i < first + n; ++i) {
    if (f[i].empty()) return column_error(i, "missing while the others of its group are given", f[i]);
    if (!parse_number(f[i], out[i - first]) || !std::isfinite(out[i - first]))
      return column_error(i, "expected a finite number", f[i]);
  }
  return true;
}

}  // namespace

core::Status check_pose_stream_header(std::string_view line) {
  line = strip_cr(line);
  if (line != kPoseStreamCsvHeader) {
    std::string m = "not a pose stream: the header must be '";
    m += kPoseStreamCsvHeader;
    m += "'";
    return core::Error{core::ErrorKind::invalid_argument, std::move(m)};
  }
  return {};
}

core::Result<core::ToolSample> parse_pose_stream_row(std::string_view line) {
  line = strip_cr(line);
  std::array<std::string_view, 12> f;
  std::size_t n = 0, start = 0;
  for (std::size_t i = 0; i <= line.size(); ++i) {
    if (i < line.size() && line[i] != ',') continue;
    if (n == f.size())
      return core::Error{core::ErrorKind::invalid_argument, "more than 12 columns"};
    f[n++] = line.substr(start, i - start);
    start = i + 1;
  }
  if (n != f.size())
    return core::Error{core::ErrorKind::invalid_argument, "expected 12 columns, got " + std::to_string(n)};
  core::ToolSample s;
  long long t = 0;
  if (!parse_number(f[0], t)) return column_error(0, "expected integer nanoseconds", f[0]);
  s.t_sample_ns = s.t_receive_ns = t;
  if (f[1].empty() || f[1].size() >= s.tool.size()) return column_error(1, "expected a tool name of 1 to 11 characters", f[1]);
  s.set_tool_name(f[1]);
  const auto status = core::tool_status_from_string(f[2]);
  if (!status) return column_error(2, "expected ok, missing, disabled, out_of_volume, partial or rejected", f[2]);
  s.status = *status;
  double p[3], q[4];
  auto pos = numbers(f, 3, 3, p);
  if (!pos) return pos.error();
  auto rot = numbers(f, 6, 4, q);
  if (!rot) return rot.error();
  // A rejected row may come without a pose (a sample the filter could not place at all).
  const bool carries_pose = s.has_pose() || s.status == core::ToolStatus::rejected;
  if (s.has_pose() && !pos.value() && !rot.value())
    return column_error(2, "a pose status needs a position or an orientation", f[2]);
  if (!carries_pose && (pos.value() || rot.value()))
    return column_error(2, "a status without a pose must leave the pose columns empty", f[2]);
  s.has_position = pos.value();
  s.has_orientation = rot.value();
  if (s.has_position) s.position_mm = {p[0], p[1], p[2]};
  if (s.has_orientation) {
    s.orientation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
    const double norm = s.orientation.norm();
    if (std::abs(norm - 1.0) > 1e-5)  // six printed decimals: |q| within ~4e-6 of 1
      return column_error(6, "expected a unit quaternion (|q| = " + std::to_string(norm) + ")", f[6]);
    s.orientation.normalize();
  }
  if (!f[10].empty()) {
    double quality = 0;
    if (!parse_number(f[10], quality) || !std::isfinite(quality) || quality < 0)
      return column_error(10, "expected empty or a number >= 0", f[10]);
    s.quality = quality;
  }
  if (!parse_number(f[11], s.device_frame)) return column_error(11, "expected an unsigned frame number", f[11]);
  return s;
}

}  // namespace lapnav::io
