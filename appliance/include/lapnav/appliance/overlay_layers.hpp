#pragma once
// The overlay a scene draws: its layers (only those the scene lists) for the corrected image's
// pinhole, the offscreen target they draw into, and what the render thread fills in for each
// frame: the instrument's drawing and the HUD's texts.
#include <optional>
#include <string_view>

#include "lapnav/appliance/scene_assets.hpp"
#include "lapnav/appliance/scene_config.hpp"
#include "lapnav/core/filter/filtered_pose.hpp"
#include "lapnav/core/pipeline/overlay_gate.hpp"
#include "lapnav/render/render_target.hpp"
#include "lapnav/render/scene.hpp"

namespace lapnav::appliance {

struct Overlay {
  render::SceneRenderer renderer;
  render::RenderTarget target;
};

// A scene without a lens calibration shows its video as it comes (an undistorted pinhole of the
// same size). `fourcc`: the capture format the video layer converts.
core::Result<Overlay> make_overlay(const SceneConfig& scene, const SceneAssets& assets, std::uint32_t fourcc);

// The volume layer's transfer function: contrast-filled vessels (140 to 220 HU, the portal
// venous phase's) in red, everything else from -200 to 400 HU clear.
render::TransferFunction contrast_vessel_transfer();

// The instrument's tip and shaft in CT space, and the nearest shown structure's closest point.
struct InstrumentDrawing {
  std::optional<render::ToolDrawing> drawing;
  std::string_view nearest;  // the nearest structure's name, one of the scene's meshes'
  double distance_mm = NAN;
};
InstrumentDrawing instrument_drawing(const core::PoseAnswer& instrument, const SceneAssets& assets);

// The HUD's texts for a frame, assigned in place: no allocation once their strings have grown.
void fill_hud(render::HudState& hud, const core::OverlayDecision& decision, const InstrumentDrawing& tool,
              const SceneConfig& scene);

}  // namespace lapnav::appliance
