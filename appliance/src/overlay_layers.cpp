#include "lapnav/appliance/overlay_layers.hpp"

#include <cmath>
#include <cstdio>

#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/core/volume/nearest_surface.hpp"

namespace lapnav::appliance {

render::TransferFunction contrast_vessel_transfer() {
  render::TransferFunction t;
  t.low = -200, t.high = 400;
  for (int hu = -200; hu <= 400; hu += 10)
    t.colour_sigma.emplace_back(0.9f, 0.3f, 0.3f, hu >= 140 && hu <= 220 ? 0.2f : 0.0f);
  return t;
}

core::Result<Overlay> make_overlay(const SceneConfig& scene, const SceneAssets& assets, std::uint32_t fourcc) {
  core::CameraModel lens = assets.lens;
  if (lens.width == 0) {
    lens.width = scene.width, lens.height = scene.height, lens.fx = lens.fy = scene.width;
    lens.cx = (scene.width - 1) / 2.0, lens.cy = (scene.height - 1) / 2.0;
  }
  const core::CameraModel corrected = core::pinhole_of(lens);
  render::SceneLayers layers;
  if (scene.video_layer) layers.video = render::SceneVideo{lens, fourcc, {}};
  if (scene.volume_layer) {
    render::SceneVolume v;
    v.volume = &*assets.ct;
    v.transfer = contrast_vessel_transfer();
    // Half the mean voxel spacing between samples, as VTK's smart volume mapper steps
    // (bench_liver_scene: the error against a quarter of it, and the time).
    v.options.step_mm = assets.ct->geometry.spacing_mm.mean() / 2;
    v.ray_spacing_px = scene.volume_ray_spacing_px;
    v.options.clip = assets.volume_crop;
    layers.volume = v;
  }
  if (scene.label_layer)
    for (const NamedMesh& m : assets.meshes) layers.labels.push_back(m.mesh);
  if (scene.hud_layer) layers.hud = render::HudFont{};
  auto renderer = render::SceneRenderer::create(corrected, layers);
  if (!renderer) return renderer.error();
  auto target = render::RenderTarget::create(corrected.width, corrected.height);
  if (!target) return target.error();
  return Overlay{std::move(renderer.value()), std::move(target.value())};
}

InstrumentDrawing instrument_drawing(const core::PoseAnswer& instrument, const SceneAssets& assets) {
  InstrumentDrawing t;
  if (!instrument.ok() || instrument.pose.flags) return t;
  const core::Pose T_ct_instrument = assets.T_field_ct.inverse() * instrument.pose.T_field_sensor;
  render::ToolDrawing d;
  d.tip_mm = T_ct_instrument.translation_mm;
  d.shaft_direction = T_ct_instrument.rotation * Eigen::Vector3d::UnitZ();
  for (const NamedMesh& m : assets.meshes) {
    const auto p = core::nearest_surface_point(m.mesh.mesh, d.tip_mm);
    if (!p) continue;
    if (!(p->distance_mm >= t.distance_mm)) {
      t.distance_mm = p->distance_mm;
      t.nearest = m.name;
      d.nearest_mm = p->point_mm;
    }
  }
  t.drawing = d;
  return t;
}

void fill_hud(render::HudState& hud, const core::OverlayDecision& decision, const InstrumentDrawing& tool,
              const SceneConfig& scene) {
  hud.overlay_shown = decision.shown();
  hud.tracking.assign(decision.shown() ? "tracking" : core::describe(decision.reason).substr(0, 24));
  hud.hidden_because.clear();
  if (!decision.shown()) hud.hidden_because.assign(core::describe(decision.reason));
  if (decision.reason == core::HideReason::pose_stale && std::isfinite(decision.pose_age_ms)) {
    char numbers[64];
    std::snprintf(numbers, sizeof numbers, " (%ld ms, limit %lld ms)", static_cast<long>(decision.pose_age_ms),
                  static_cast<long long>(scene.gate.max_pose_age_ns / 1'000'000));
    hud.hidden_because.append(numbers);
  }
  hud.pose_age_ms = decision.pose_age_ms;
  hud.tip_nearest.assign(!scene.tools_layer ? "" : tool.nearest.empty() ? "no instrument" : tool.nearest);
  hud.tip_distance_mm = tool.distance_mm;
}

}  // namespace lapnav::appliance
