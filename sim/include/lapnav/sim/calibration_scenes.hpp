#pragma once
// Ground truth for the calibrations, shared by the tests and the benchmarks:
// detections of a pattern from random poses through a known lens, and hand-eye stations of a
// known sensor-to-camera transform read through tracker and camera noise.
#include <random>
#include <vector>

#include "lapnav/core/calib/camera_calibration.hpp"
#include "lapnav/core/calib/hand_eye.hpp"
#include "lapnav/core/calib/hand_eye_images.hpp"
#include "lapnav/core/calib/pattern.hpp"

namespace lapnav::sim {

// A pose that puts the pattern's centre 220-340 mm in front, tilted up to tilt_max_deg about
// a random in-plane axis and turned a little about the viewing axis, its image shifted off
// centre by up to `spread` of the field.
core::Pose random_target_pose(std::mt19937& rng, const core::calib::Pattern& pattern, double tilt_max_deg,
                              double spread);

// n views whose every feature lands inside the image, each detection with Gaussian noise.
std::vector<core::calib::TargetView> simulated_target_views(const core::CameraModel& camera,
                                                            const core::calib::Pattern& pattern, int n, double noise_px,
                                                            unsigned seed, double tilt_max_deg = 40,
                                                            double spread = 1.0);

struct HandEyeWorld {
  core::Pose T_sensor_camera{Eigen::Quaterniond(Eigen::AngleAxisd(0.6, Eigen::Vector3d(0.3, -1, 0.4).normalized())),
                             {12, -7, 35}};
  core::Pose T_field_target{Eigen::Quaterniond(Eigen::AngleAxisd(2.0, Eigen::Vector3d(1, 0.2, 0.1).normalized())),
                            {-40, 120, -260}};
};

// Stations with the camera 250-350 mm from the target, tilted up to tilt_deg about random
// axes (or only about *only_axis), each reading disturbed by `noise` (one sd per axis).
std::vector<core::calib::HandEyeStation> simulated_hand_eye_stations(const HandEyeWorld& world, int n,
                                                                     const core::calib::HandEyeNoise& noise,
                                                                     unsigned seed, double tilt_deg = 35,
                                                                     const Eigen::Vector3d* only_axis = nullptr);

// Stations of the same world seen through a lens: the target's features detected with pixel
// noise (pixel_sd per axis) and each camera pose found from them by solvePnP, as the unit does;
// the tracker's readings disturbed as above. The pattern's centre is near the optical axis.
struct HandEyeImageScene {
  std::vector<core::calib::HandEyeImageStation> images;
  std::vector<core::calib::HandEyeStation> poses;  // the same stations, T_camera_target from solvePnP
};
HandEyeImageScene simulated_hand_eye_images(const HandEyeWorld& world, const core::CameraModel& camera,
                                            const core::calib::Pattern& pattern, int n, double pixel_sd,
                                            const core::calib::HandEyeNoise& tracker_noise, unsigned seed,
                                            double tilt_deg = 35);

}  // namespace lapnav::sim
