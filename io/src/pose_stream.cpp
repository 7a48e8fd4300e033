#include "lapnav/io/pose_stream.hpp"

#include <array>

namespace lapnav::io {

void PoseStreamWriter::write_header() {
  if (format_ == PoseStreamFormat::csv) std::fprintf(out_, "%s\n", kPoseStreamCsvHeader.data());
}

void PoseStreamWriter::write(const core::ToolSample& s) {
  const bool pose = s.has_pose();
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

}  // namespace lapnav::io
