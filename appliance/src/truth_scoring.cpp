#include "lapnav/appliance/truth_scoring.hpp"

#include <algorithm>

#include "lapnav/sim/overlay_truth.hpp"

namespace lapnav::appliance {

void score_frame(const sim::World& world, const SceneAssets& assets, const core::Pose& T_field_sensor_used,
                 std::int64_t t_stamp_ns, std::int64_t t_exposure_ns, FrameRecord& record, RunResult& result) {
  const sim::UnitCalibration unit{assets.lens, assets.T_sensor_camera, assets.T_field_ct};
  double sum_px = 0, sum_mm = 0, sum_tracker = 0, sum_timing = 0, sum_calibration = 0, max_px = 0;
  int n = 0;
  for (const sim::WorldTarget& target : assets.targets) {
    const auto e = sim::overlay_error_parts(world, unit, T_field_sensor_used, t_stamp_ns, t_exposure_ns, target.ct_mm);
    if (!e) continue;
    ++n;
    sum_px += e->total_px, sum_mm += e->total_mm, max_px = std::max(max_px, e->total_px);
    sum_tracker += e->tracker_px, sum_timing += e->timing_px, sum_calibration += e->calibration_px;
    result.error_px.record(e->total_px);
    result.error_mm.record(e->total_mm);
  }
  if (n == 0) return;
  record.error_px = sum_px / n, record.error_mm = sum_mm / n, record.max_error_px = max_px;
  record.tracker_px = sum_tracker / n, record.timing_px = sum_timing / n, record.calibration_px = sum_calibration / n;
  result.tracker_px.record(record.tracker_px);
  result.timing_px.record(record.timing_px);
  result.calibration_px.record(record.calibration_px);
}

}  // namespace lapnav::appliance
