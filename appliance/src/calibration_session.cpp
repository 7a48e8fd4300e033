#include "lapnav/appliance/calibration_session.hpp"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "lapnav/core/calib/target_detection.hpp"
#include "lapnav/io/camera_file.hpp"
#include "lapnav/io/pose_stream.hpp"

namespace lapnav::appliance {

core::Result<ToolPoses> read_tool_poses(const std::string& path, const std::string& wanted) {
  auto opened = io::open_pose_stream(path);
  if (!opened) return opened.error();
  io::CsvReader& row = opened.value();
  ToolPoses out;
  std::vector<std::string> tools;
  auto read = row.each_row([&]() -> core::Status {
    auto s = io::read_pose_stream_row(row);
    if (!s) return s.error();
    const std::string tool(s.value().tool_name());
    if (std::find(tools.begin(), tools.end(), tool) == tools.end()) tools.push_back(tool);
    if (tool != (wanted.empty() ? tools.front() : wanted)) return {};
    if (!s.value().has_pose() || !s.value().has_position || !s.value().has_orientation) return {};
    out.poses.push_back({s.value().t_sample_ns, {s.value().orientation, s.value().position_mm}});
    out.every_qz_zero = out.every_qz_zero && s.value().orientation.z() == 0;
    return {};
  });
  if (!read) return read.error();
  if (wanted.empty() && tools.size() > 1) {
    std::string list;
    for (const auto& t : tools) list += (list.empty() ? "" : ", ") + t;
    return core::invalid(path + " holds several tools (" + list + "): choose one with --tool");
  }
  if (!wanted.empty() && std::find(tools.begin(), tools.end(), wanted) == tools.end())
    return core::invalid(path + " has no tool " + wanted);
  out.tool = wanted.empty() ? (tools.empty() ? std::string("?") : tools.front()) : wanted;
  out.every_qz_zero = out.every_qz_zero && !out.poses.empty();
  return out;
}

namespace {

// A pose written as seven columns from `first`: x_mm, y_mm, z_mm, qw, qx, qy, qz.
core::Result<core::Pose> read_pose(const io::CsvReader& row, std::size_t first) {
  double v[7];
  for (std::size_t k = 0; k < 7; ++k) {
    auto n = row.number(first + k);
    if (!n) return n.error();
    v[k] = n.value();
  }
  const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
  if (std::abs(q.norm() - 1) > 1e-3)
    return row.error(first + 3, "expected a unit quaternion (|q| = " + std::to_string(q.norm()) + ")");
  return core::Pose{q.normalized(), {v[0], v[1], v[2]}};
}

}  // namespace

core::Result<std::vector<core::calib::HandEyeStation>> read_pairs(const std::string& path) {
  return io::read_csv_rows<core::calib::HandEyeStation>(
      path,
      {"sensor_x_mm", "sensor_y_mm", "sensor_z_mm", "sensor_qw", "sensor_qx", "sensor_qy", "sensor_qz", "target_x_mm",
       "target_y_mm", "target_z_mm", "target_qw", "target_qx", "target_qy", "target_qz"},
      [](const io::CsvReader& row) -> core::Result<core::calib::HandEyeStation> {
        auto sensor = read_pose(row, 0);
        if (!sensor) return sensor.error();
        auto target = read_pose(row, 7);
        if (!target) return target.error();
        return core::calib::HandEyeStation{sensor.value(), target.value()};
      });
}

core::Result<std::vector<core::calib::TimedPose>> read_camera_poses(const std::string& path) {
  return io::read_csv_rows<core::calib::TimedPose>(
      path, {"t_ns", "x_mm", "y_mm", "z_mm", "qw", "qx", "qy", "qz"},
      [](const io::CsvReader& row) -> core::Result<core::calib::TimedPose> {
        auto t = row.integer(0);
        if (!t) return t.error();
        auto pose = read_pose(row, 1);
        if (!pose) return pose.error();
        return core::calib::TimedPose{t.value(), pose.value()};
      });
}

namespace {

// One row of a session's frames.csv, as `lapnav capture --out DIR --png` writes it.
struct SessionFrame {
  std::uint32_t sequence = 0;
  std::int64_t t_capture_ns = 0;
};

core::Result<std::vector<SessionFrame>> read_session_frames(const std::string& path, const core::CameraModel& lens) {
  if (!std::filesystem::exists(path))
    return core::invalid("cannot read " + path + " (a session is what lapnav capture --out DIR --png writes)");
  return io::read_csv_rows<SessionFrame>(
      path, {"sequence", "t_capture_ns", "t_dequeued_ns", "width", "height", "format"},
      [&lens](const io::CsvReader& row) -> core::Result<SessionFrame> {
        auto sequence = row.unsigned_integer(0);
        if (!sequence) return sequence.error();
        auto t = row.integer(1);
        if (!t) return t.error();
        if (auto dequeued = row.integer(2); !dequeued) return dequeued.error();
        auto width = row.unsigned_integer(3);
        if (!width) return width.error();
        auto height = row.unsigned_integer(4);
        if (!height) return height.error();
        if (width.value() != lens.width || height.value() != lens.height)
          return row.row_error("frames are " + std::to_string(width.value()) + "x" + std::to_string(height.value()) +
                               ", the camera file is for " + std::to_string(lens.width) + "x" +
                               std::to_string(lens.height));
        return SessionFrame{sequence.value(), t.value()};
      });
}

}  // namespace

core::Result<Session> read_session(const std::string& dir, const core::calib::Pattern& pattern,
                                   const std::string& intrinsics, const std::string& tool) {
  auto lens = io::read_camera_model(intrinsics);
  if (!lens) return lens.error();
  auto tracker = read_tool_poses(dir + "/tracker.csv", tool);
  if (!tracker) return tracker.error();
  auto frames = read_session_frames(dir + "/frames.csv", lens.value());
  if (!frames) return frames.error();
  Session s{tracker.value().tool, std::move(tracker.value().poses), {}, {}, lens.value()};
  for (const auto& [sequence, t_capture] : frames.value()) {
    char name[32];
    std::snprintf(name, sizeof name, "/frame_%06u.png", sequence);
    const cv::Mat grey = cv::imread(dir + name, cv::IMREAD_GRAYSCALE);
    if (grey.empty()) {
      std::printf("frame %u: skipped: %s%s is missing or unreadable\n", sequence, dir.c_str(), name);
      continue;
    }
    auto d = core::calib::detect_pattern(grey, pattern);
    if (!d) {
      std::printf("frame %u: skipped: %s\n", sequence, d.error().message.c_str());
      continue;
    }
    const auto target_mm = core::calib::target_points_mm(pattern, d.value());
    auto pose = core::calib::target_pose(lens.value(), d.value().image_px, target_mm);
    if (!pose || pose.value().rms_px > 2.0) {
      std::printf("frame %u: skipped: %s\n", sequence,
                  pose ? ("its pose reprojects " + std::to_string(pose.value().rms_px) + " px RMS").c_str()
                       : pose.error().message.c_str());
      continue;
    }
    s.target.push_back({t_capture, pose.value().T_camera_target});
    s.features.push_back({name + 1, d.value().image_px, target_mm});
  }
  std::printf("session %s: %zu frames with the target, %zu tracker poses of tool %s\n", dir.c_str(), s.target.size(),
              s.tracker.size(), s.tool.c_str());
  return s;
}

SessionStations session_stations(const Session& session, double offset_ms) {
  SessionStations out;
  const auto offset_ns = static_cast<std::int64_t>(offset_ms * 1e6);
  for (std::size_t i = 0; i < session.target.size(); ++i) {
    const auto& f = session.target[i];
    const auto sensor = core::calib::pose_at(session.tracker, f.t_ns + offset_ns, 100'000'000);
    if (!sensor) continue;
    out.poses.push_back({*sensor, f.pose});
    if (i < session.features.size())
      out.images.push_back({*sensor, session.features[i].image_px, session.features[i].target_mm});
  }
  return out;
}

}  // namespace lapnav::appliance
