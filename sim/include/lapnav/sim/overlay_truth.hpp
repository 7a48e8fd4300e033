#pragma once
// How far the overlay of a plan's point is from where the video shows it, from the world's truth
// (accuracy on every simulated run). A frame was exposed at t_exposure and stamped
// t_stamp by the capture; the unit drew the point with the sensor pose it had for t_stamp and its
// own calibrations (lens, hand-eye, registration). In the corrected image (the overlay's camera):
//   seen   where the video layer shows the point: its true pixel in the capture, through the
//          true lens at the true pose (eq. 4.16 with the truth), undistorted by the unit's lens;
//   drawn  where the overlay puts it: the unit's eq. 4.16 projected by the unit's pinhole.
// total_px = |seen - drawn|; total_mm is thesis eq. 4.17: the distance from the point to the ray
// through its true pixel, taken into CT space by the unit's pose. The parts, each with the others
// true (true lens, hand-eye and registration unless said):
//   tracker      the unit's sensor pose against the true one at t_stamp (noise, filter lag, the
//                tracker's clock mapping);
//   timing       the true sensor pose at t_stamp against t_exposure (the video's timestamps);
//   calibration  the unit's lens, hand-eye and registration at the true pose of t_exposure
//                (breathing, which the static registration cannot follow, counts here).
// The parts do not add up exactly (errors are vectors), but each is what its source alone does.
#include <optional>

#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/sim/world.hpp"

namespace lapnav::sim {

struct UnitCalibration {
  core::CameraModel lens;
  core::Pose T_sensor_camera, T_field_ct;
};

struct OverlayErrorParts {
  double total_px = 0, total_mm = 0;
  double tracker_px = 0, timing_px = 0, calibration_px = 0;
};

// None where the point is not in the captured image or the unit's lens cannot undistort its pixel.
std::optional<OverlayErrorParts> overlay_error_parts(const World& world, const UnitCalibration& unit,
                                                     const core::Pose& T_field_sensor_used, std::int64_t t_stamp_ns,
                                                     std::int64_t t_exposure_ns, const Eigen::Vector3d& p_ct);

}  // namespace lapnav::sim
