#pragma once
// The calibrations' inputs: pose streams, pairs.csv, camera_poses.csv, and a
// calibration session on disk: what `lapnav capture --out DIR` and
// `lapnav track > DIR/tracker.csv` write while the laparoscope looks at the fixed target:
//   DIR/frames.csv         sequence,t_capture_ns,t_dequeued_ns,width,height,format
//   DIR/frame_NNNNNN.png   each frame, named by its sequence number
//   DIR/tracker.csv        the pose stream of the laparoscope's sensor
// read into the target's pose per frame (detection, then solvePnP through the calibrated lens)
// and the sensor's pose at each frame's capture time.
#include <string>
#include <vector>

#include "lapnav/core/calib/camera_calibration.hpp"
#include "lapnav/core/calib/hand_eye.hpp"
#include "lapnav/core/calib/hand_eye_images.hpp"
#include "lapnav/core/calib/pattern.hpp"
#include "lapnav/core/calib/temporal_calibration.hpp"

namespace lapnav::appliance {

// One tool's poses from a pose stream (`lapnav track` CSV): the rows with a full pose. With
// no tool named the file must hold one.
struct ToolPoses {
  std::string tool;
  std::vector<core::calib::TimedPose> poses;
  bool every_qz_zero = true;  // NDI's 5-DOF convention
};
core::Result<ToolPoses> read_tool_poses(const std::string& path, const std::string& tool);

// pairs.csv: one station per row, T_field_sensor then T_camera_target (mm, unit quaternions):
// sensor_x_mm,...,sensor_qz,target_x_mm,...,target_qz.
core::Result<std::vector<core::calib::HandEyeStation>> read_pairs(const std::string& path);

// camera_poses.csv: t_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz per frame: T_camera_target, the target's
// pose found in the frame captured at t_ns.
core::Result<std::vector<core::calib::TimedPose>> read_camera_poses(const std::string& path);

struct Session {
  std::string tool;
  std::vector<core::calib::TimedPose> tracker;  // T_field_sensor
  std::vector<core::calib::TimedPose> target;   // T_camera_target at each usable frame's capture time
  std::vector<core::calib::TargetView>
      features;            // the detections each target pose was found from (session folders only)
  core::CameraModel lens;  // the camera file's (session folders only)
};

// Frames without the whole pattern, or whose pose reprojects worse than 2 px, are skipped and
// said so on stdout.
core::Result<Session> read_session(const std::string& dir, const core::calib::Pattern& pattern,
                                   const std::string& intrinsics, const std::string& tool);

// Stations: each usable frame with the sensor's pose at (capture time + offset), interpolated
// between tracker samples no more than 100 ms apart; as camera poses, and (from a session
// folder) as the features seen.
struct SessionStations {
  std::vector<core::calib::HandEyeStation> poses;
  std::vector<core::calib::HandEyeImageStation> images;
};
SessionStations session_stations(const Session& session, double offset_ms);

}  // namespace lapnav::appliance
