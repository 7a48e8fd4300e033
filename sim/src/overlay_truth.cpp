#include "lapnav/sim/overlay_truth.hpp"

#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/core/registration/overlay_chain.hpp"
#include "lapnav/core/registration/overlay_error.hpp"

namespace lapnav::sim {
namespace {

std::optional<Eigen::Vector2d> drawn_at(const core::CameraModel& lens, const core::Pose& T_camera_ct,
                                        const Eigen::Vector3d& p_ct) {
  return core::pinhole_of(lens).project(T_camera_ct.apply(p_ct));
}

}  // namespace

std::optional<OverlayErrorParts> overlay_error_parts(const World& world, const UnitCalibration& unit,
                                                     const core::Pose& T_field_sensor_used, std::int64_t t_stamp_ns,
                                                     std::int64_t t_exposure_ns, const Eigen::Vector3d& p_ct) {
  const core::CameraModel& true_lens = world.config().lens;
  const core::Pose& true_hand_eye = world.config().T_sensor_camera;
  const core::Pose true_field_ct = world.T_field_ct(t_exposure_ns);
  const auto captured = true_lens.project(world.T_camera_ct(t_exposure_ns).apply(p_ct));
  if (!captured || captured->x() < 0 || captured->y() < 0 || captured->x() > true_lens.width - 1 ||
      captured->y() > true_lens.height - 1)
    return std::nullopt;
  const auto undistorted = unit.lens.undistort(unit.lens.from_pixel(*captured));
  if (!undistorted) return std::nullopt;
  const Eigen::Vector2d seen = core::pinhole_of(unit.lens).to_pixel(*undistorted);

  const core::Pose used = core::camera_from_ct(T_field_sensor_used, unit.T_sensor_camera, unit.T_field_ct);
  const auto drawn = drawn_at(unit.lens, used, p_ct);
  const auto true_at_stamp =
      drawn_at(true_lens, core::camera_from_ct(world.T_field_sensor(t_stamp_ns), true_hand_eye, true_field_ct), p_ct);
  const auto true_at_exposure = drawn_at(
      true_lens, core::camera_from_ct(world.T_field_sensor(t_exposure_ns), true_hand_eye, true_field_ct), p_ct);
  const auto tracker_only =
      drawn_at(true_lens, core::camera_from_ct(T_field_sensor_used, true_hand_eye, true_field_ct), p_ct);
  const auto calibration_only =
      drawn_at(unit.lens,
               core::camera_from_ct(world.T_field_sensor(t_exposure_ns), unit.T_sensor_camera, unit.T_field_ct), p_ct);
  const auto mm = core::registration::overlay_error(unit.lens, used, *captured, p_ct);
  if (!drawn || !true_at_stamp || !true_at_exposure || !tracker_only || !calibration_only || !mm) return std::nullopt;
  OverlayErrorParts e;
  e.total_px = (seen - *drawn).norm();
  e.total_mm = mm.value().distance_mm;
  e.tracker_px = (*tracker_only - *true_at_stamp).norm();
  e.timing_px = (*true_at_stamp - *true_at_exposure).norm();
  e.calibration_px = (seen - *calibration_only).norm();
  return e;
}

}  // namespace lapnav::sim
