#pragma once
// Pivot calibration of a tracked pointer: the pointer's tip rests in a divot while
// its handle is swung about it, so every sample i satisfies
//   R_i p_tip + t_i = p_pivot          (T_field_sensor_i = (R_i, t_i))
// three linear equations in the six unknowns (p_tip in the sensor frame, p_pivot in the
// field), solved by least squares over all samples, after RANSAC on triples of samples has
// set aside the ones that do not fit (the tip slipped, a distortion spike).
// For a 5-DOF sensor (NDI's qz = 0 convention: the roll about the coil axis is not measured)
// only a tip on the coil axis is defined: p_tip = (0, 0, d), four unknowns.
#include <vector>

#include "lapnav/core/geometry/pose.hpp"

namespace lapnav::core::calib {

struct PivotOptions {
  bool five_dof = false;
  double inlier_mm = 2.0;     // a sample fits when its residual is within this
  double min_spread_deg = 5;  // the least RMS rotation spread accepted (about a 20 deg swing)
  int ransac_iterations = 300;
  unsigned seed = 1;
};

struct PivotCalibration {
  Eigen::Vector3d tip_mm = Eigen::Vector3d::Zero();     // in the sensor frame
  Eigen::Vector3d pivot_mm = Eigen::Vector3d::Zero();   // in the field frame
  Eigen::Vector3d tip_sd_mm = Eigen::Vector3d::Zero();  // one standard deviation per axis
  double rms_mm = 0;                                    // residual of the inliers
  double spread_deg = 0;                                // RMS spread of the rotations in their least-spread direction
  std::size_t inliers = 0, outliers = 0;
  std::vector<bool> inlier;  // per sample
};

// Refused, with the reason: fewer than 4 samples, a non-finite pose, a rotation spread below
// min_spread_deg (the tip is then not determined), or fewer than half the samples (or fewer
// than four) fitting.
Result<PivotCalibration> calibrate_pivot(const std::vector<Pose>& T_field_sensor, const PivotOptions& options = {});

}  // namespace lapnav::core::calib
