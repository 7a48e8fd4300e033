#pragma once
// Fiducials in the tracker's field: touched with a tracked, pivot-calibrated pointer
// and held still. At each sample the tip is T_field_pointer applied to the pointer's tip
// offset (from `lapnav calibrate pivot`); a digitised point is the mean tip over a still
// window: at least `window_s` long, with no gap over `max_gap_s`, in which the tips' RMS
// distance from their mean stays within `still_rms_mm`. Between windows the pointer moves.
#include <cstdint>
#include <vector>

#include "lapnav/core/calib/temporal_calibration.hpp"

namespace lapnav::core::registration {

struct StillWindowOptions {
  double window_s = 1.0;
  double still_rms_mm = 0.25;
  double max_gap_s = 0.2;
  std::size_t min_samples = 8;
};

struct DigitisedPoint {
  Eigen::Vector3d tip_mm = Eigen::Vector3d::Zero();  // in the field
  double spread_rms_mm = 0;
  std::size_t samples = 0;
  std::int64_t t_first_ns = 0, t_last_ns = 0;
};

// Every maximal still window in a time-ordered pose stream of the pointer, in time order.
std::vector<DigitisedPoint> still_points(const std::vector<calib::TimedPose>& pointer, const Eigen::Vector3d& tip_mm,
                                         const StillWindowOptions& options = {});

}  // namespace lapnav::core::registration
