#pragma once
// Hand-eye calibration: the sensor on the laparoscope to its camera (thesis sec. 4.4,
// eq. 4.9-4.14). At station i the tracker reads N_i = T_field_sensor and the camera sees the
// fixed target as E_i = T_camera_target, so T_field_target = N_i X E_i for every i with
// X = T_sensor_camera. Two stations give A X = X B with
//   A = N_j^-1 N_i (the sensor's motion),  B = E_j E_i^-1 (the camera's motion)   (4.10, 4.11)
// and, split into rotation and translation,
//   R_A R_X = R_X R_B,   (R_A - I) t_X = R_X t_B - t_A                          (4.13, 4.14)
// Solved in closed form by Tsai-Lenz (modified Rodrigues vectors), Park-Martin (the log map
// and a Procrustes fit) and Daniilidis (dual quaternions); then refined with Y =
// T_field_target on every station's closure Y^-1 N_i X E_i = I: the rotations of X and Y by
// Gauss-Newton on the closures' rotations, then both translations by linear least squares,
// then both together by maximum likelihood: each closure whitened by its covariance, which
// the tracker's and the camera's noise give it through the lever arms (a closure's translation
// error is mostly the tracker's angular noise times the 300 mm lever to the target, so it is
// correlated with the rotation's, and a diagonal weight would do worse than the closed forms).
// Stations that do not close are set aside once; the uncertainty of X comes from a bootstrap
// over the stations.
#include <vector>

#include "lapnav/core/geometry/pose.hpp"

namespace lapnav::core::calib {

struct HandEyeStation {
  Pose T_field_sensor;   // the tracker's reading
  Pose T_camera_target;  // the target's pose from the camera (solvePnP or the calibration)
};

enum class HandEyeMethod { tsai_lenz, park_martin, daniilidis };

// The readings' noise (one standard deviation per axis), which weighs the final fit: an EM
// sensor in a clean field, and a target's pose from a PAL image.
struct HandEyeNoise {
  double tracker_mm = 0.3, tracker_deg = 0.15;
  double camera_mm = 0.3, camera_deg = 0.1;
};

struct HandEyeOptions {
  HandEyeNoise noise;
  double min_pair_rotation_deg = 5;  // station pairs closer in rotation are not used
  double min_rotation_deg = 10;      // refused when no pair turns this much
  double min_axis_spread_deg = 5;    // refused when every pair turns about one axis (within this)
  double outlier_factor = 4;         // a station this many times the median closure error is set aside
  int bootstrap = 100;               // resamples for the uncertainty (0: none)
  unsigned seed = 1;
};

// One closed-form solution; refused with a reason when the stations cannot determine X.
Result<Pose> solve_hand_eye(const std::vector<HandEyeStation>& stations, HandEyeMethod method,
                            const HandEyeOptions& options = {});

struct HandEyeCalibration {
  Pose T_sensor_camera;
  Pose T_field_target;
  double rotation_sd_deg = 0;  // bootstrap: RMS angle about the estimate
  Eigen::Vector3d translation_sd_mm = Eigen::Vector3d::Zero();
  double closure_rms_mm = 0, closure_rms_deg = 0;  // how well the stations close, after refinement
  std::vector<double> closure_mm, closure_deg;     // per station
  std::vector<std::size_t> set_aside;              // stations that did not close
  std::size_t pairs = 0;                           // station pairs with enough rotation
  // How distinct the pairs' rotation axes are: s with every axis within s of one line (0: all
  // parallel, refused below min_axis_spread_deg; 90: turned about all directions alike), and
  // the sensor's axis it was turned about least: where another station would help most.
  double axis_spread_deg = 0;
  Eigen::Vector3d least_turned_axis = Eigen::Vector3d::UnitZ();
  HandEyeMethod initial = HandEyeMethod::park_martin;  // the closed form the refinement started from
};

Result<HandEyeCalibration> calibrate_hand_eye(const std::vector<HandEyeStation>& stations,
                                              const HandEyeOptions& options = {});

}  // namespace lapnav::core::calib
