#pragma once
// A simulated frame scored against the world's truth: each of the plan's targets in view, drawn
// with the pose the unit used, against where the card's picture showed it
// (sim/overlay_truth.hpp: the total in pixels and in millimetres by thesis eq. 4.17, and each
// cause alone). The frame's record gets the means over its targets; the run's histograms get
// every target's error and each frame's means of the parts.
#include <cstdint>

#include "lapnav/appliance/frame_log.hpp"
#include "lapnav/appliance/run_result.hpp"
#include "lapnav/appliance/scene_assets.hpp"
#include "lapnav/sim/world.hpp"

namespace lapnav::appliance {

// `t_stamp_ns`: the frame's capture time as the unit saw it; `t_exposure_ns`: when the card
// truly exposed it. A frame with no target in view leaves the record as it was.
void score_frame(const sim::World& world, const SceneAssets& assets, const core::Pose& T_field_sensor_used,
                 std::int64_t t_stamp_ns, std::int64_t t_exposure_ns, FrameRecord& record, RunResult& result);

}  // namespace lapnav::appliance
