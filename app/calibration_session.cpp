#include "calibration_session.hpp"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <fstream>

#include "lapnav/core/calib/target_detection.hpp"
#include "lapnav/io/camera_file.hpp"
#include "lapnav/io/pose_stream.hpp"

namespace lapnav::app {

core::Result<ToolPoses> read_tool_poses(const std::string& path, const std::string& wanted) {
  const auto refuse = [](const std::string& m) { return core::Error{core::ErrorKind::invalid_argument, m}; };
  std::ifstream in(path);
  if (!in) return refuse("cannot read " + path);
  std::string line;
  if (!std::getline(in, line)) return refuse(path + ": empty file");
  if (auto st = io::check_pose_stream_header(line); !st) return refuse(path + ":1: " + st.error().message);
  ToolPoses out;
  std::vector<std::string> tools;
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    auto s = io::parse_pose_stream_row(line);
    if (!s) return refuse(path + ":" + std::to_string(n) + ": " + s.error().message);
    const std::string tool(s.value().tool_name());
    if (std::find(tools.begin(), tools.end(), tool) == tools.end()) tools.push_back(tool);
    if (tool != (wanted.empty() ? tools.front() : wanted)) continue;
    if (!s.value().has_pose() || !s.value().has_position || !s.value().has_orientation) continue;
    out.poses.push_back({s.value().t_sample_ns, {s.value().orientation, s.value().position_mm}});
    out.every_qz_zero = out.every_qz_zero && s.value().orientation.z() == 0;
  }
  if (wanted.empty() && tools.size() > 1) {
    std::string list;
    for (const auto& t : tools) list += (list.empty() ? "" : ", ") + t;
    return refuse(path + " holds several tools (" + list + "): choose one with --tool");
  }
  if (!wanted.empty() && std::find(tools.begin(), tools.end(), wanted) == tools.end()) return refuse(path + " has no tool " + wanted);
  out.tool = wanted.empty() ? (tools.empty() ? std::string("?") : tools.front()) : wanted;
  out.every_qz_zero = out.every_qz_zero && !out.poses.empty();
  return out;
}

// pairs.csv: one station per row, T_field_sensor then T_camera_target (mm, unit quaternions).
constexpr const char* kPairsHeader =
    "sensor_x_mm,sensor_y_mm,sensor_z_mm,sensor_qw,sensor_qx,sensor_qy,sensor_qz,"
    "target_x_mm,target_y_mm,target_z_mm,target_qw,target_qx,target_qy,target_qz";

core::Result<std::vector<core::calib::HandEyeStation>> read_pairs(const std::string& path) {
  std::ifstream in(path);
  if (!in) return core::Error{core::ErrorKind::invalid_argument, "cannot read " + path};
  std::string line;
  if (!std::getline(in, line) || line != kPairsHeader)
    return core::Error{core::ErrorKind::invalid_argument, path + ":1: expected the header " + std::string(kPairsHeader)};
  std::vector<core::calib::HandEyeStation> out;
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    double v[14];
    std::size_t pos = 0;
    int k = 0;
    for (; k < 14; ++k) {
      const std::size_t comma = line.find(',', pos);
      const std::string field = line.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
      char* end = nullptr;
      v[k] = std::strtod(field.c_str(), &end);
      if (field.empty() || *end != '\0' || !std::isfinite(v[k]))
        return core::Error{core::ErrorKind::invalid_argument,
                           path + ":" + std::to_string(n) + ": column " + std::to_string(k + 1) + " is not a finite number"};
      if (comma == std::string::npos) break;
      pos = comma + 1;
    }
    if (k != 13) return core::Error{core::ErrorKind::invalid_argument, path + ":" + std::to_string(n) + ": expected 14 columns"};
    const Eigen::Quaterniond qs(v[3], v[4], v[5], v[6]), qt(v[10], v[11], v[12], v[13]);
    if (std::abs(qs.norm() - 1) > 1e-3 || std::abs(qt.norm() - 1) > 1e-3)
      return core::Error{core::ErrorKind::invalid_argument, path + ":" + std::to_string(n) + ": a quaternion is not unit"};
    out.push_back({{qs.normalized(), {v[0], v[1], v[2]}}, {qt.normalized(), {v[7], v[8], v[9]}}});
  }
  return out;
}

// camera_poses.csv: t_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz per frame: T_camera_target (the target's
// pose found in the frame captured at t_ns).
constexpr const char* kCameraPosesHeader = "t_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz";

core::Result<std::vector<core::calib::TimedPose>> read_camera_poses(const std::string& path) {
  const auto refuse = [](const std::string& m) { return core::Error{core::ErrorKind::invalid_argument, m}; };
  std::ifstream in(path);
  if (!in) return refuse("cannot read " + path);
  std::string line;
  if (!std::getline(in, line) || line != kCameraPosesHeader) return refuse(path + ":1: expected the header " + std::string(kCameraPosesHeader));
  std::vector<core::calib::TimedPose> out;
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    long long t = 0;
    double v[7];
    char extra = 0;
    if (std::sscanf(line.c_str(), "%lld,%lf,%lf,%lf,%lf,%lf,%lf,%lf%c", &t, &v[0], &v[1], &v[2], &v[3], &v[4], &v[5], &v[6], &extra) != 8)
      return refuse(path + ":" + std::to_string(n) + ": expected " + kCameraPosesHeader);
    const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
    if (!std::isfinite(v[0] + v[1] + v[2])) return refuse(path + ":" + std::to_string(n) + ": the position is not finite");
    if (!std::isfinite(q.norm()) || std::abs(q.norm() - 1) > 1e-3)
      return refuse(path + ":" + std::to_string(n) + ": the quaternion is not unit");
    out.push_back({static_cast<std::int64_t>(t), {q.normalized(), {v[0], v[1], v[2]}}});
  }
  return out;
}

core::Result<Session> read_session(const std::string& dir, const core::calib::Pattern& pattern, const std::string& intrinsics,
                                   const std::string& tool) {
  const auto refuse = [](const std::string& m) { return core::Error{core::ErrorKind::invalid_argument, m}; };
  auto lens = io::read_camera_model(intrinsics);
  if (!lens) return lens.error();
  auto tracker = read_tool_poses(dir + "/tracker.csv", tool);
  if (!tracker) return tracker.error();
  Session s{tracker.value().tool, std::move(tracker.value().poses), {}, {}, lens.value()};
  std::ifstream frames(dir + "/frames.csv");
  if (!frames) return refuse("cannot read " + dir + "/frames.csv (a session is what lapnav capture --out writes)");
  std::string line;
  if (!std::getline(frames, line) || line != "sequence,t_capture_ns,t_dequeued_ns,width,height,format")
    return refuse(dir + "/frames.csv:1: expected the header sequence,t_capture_ns,t_dequeued_ns,width,height,format");
  for (int n = 2; std::getline(frames, line); ++n) {
    unsigned sequence = 0, width = 0, height = 0;
    long long t_capture = 0, t_dequeued = 0;
    char format[8] = {};
    if (std::sscanf(line.c_str(), "%u,%lld,%lld,%u,%u,%7s", &sequence, &t_capture, &t_dequeued, &width, &height, format) != 6)
      return refuse(dir + "/frames.csv:" + std::to_string(n) + ": expected sequence,t_capture_ns,t_dequeued_ns,width,height,format");
    if (width != lens.value().width || height != lens.value().height)
      return refuse(dir + "/frames.csv:" + std::to_string(n) + ": frames are " + std::to_string(width) + "x" + std::to_string(height) +
                    ", the camera file is for " + std::to_string(lens.value().width) + "x" + std::to_string(lens.value().height));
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
                  pose ? ("its pose reprojects " + std::to_string(pose.value().rms_px) + " px RMS").c_str() : pose.error().message.c_str());
      continue;
    }
    s.target.push_back({static_cast<std::int64_t>(t_capture), pose.value().T_camera_target});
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
    if (i < session.features.size()) out.images.push_back({*sensor, session.features[i].image_px, session.features[i].target_mm});
  }
  return out;
}

}  // namespace lapnav::app
