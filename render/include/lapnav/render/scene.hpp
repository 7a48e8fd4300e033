#pragma once
// A scene's renderer (docs/architecture.md "Scenes"): the
// layers a scene lists, and only those, made once and drawn in the overlay's order,
//   video   the undistorted frame, opaque (black where a scene has no video);
//   volume  the CT's ray casting, premultiplied over it (a ray a pixel, or fewer spread over them);
//   labels  the planning's surfaces, order-independent, over both, hidden behind where the
//           volume is opaque (its depth, in a target with a depth buffer);
//   tools   each tracked instrument's shaft and tip, and a line from the tip to the nearest
//           structure's closest point (drawn by the HUD layer, which a scene with tools needs);
//   HUD     the status line, and the banner saying why whenever the overlay is hidden.
// A layer the scene does not list has no GL object at all: no volume, no 3D texture and no
// ray-casting program. All layers draw for the corrected image's pinhole, the overlay's camera.
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "lapnav/camera/frame.hpp"
#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/core/volume/volume.hpp"
#include "lapnav/render/hud_layer.hpp"
#include "lapnav/render/label_layer.hpp"
#include "lapnav/render/video_layer.hpp"
#include "lapnav/render/volume_image.hpp"
#include "lapnav/render/volume_layer.hpp"

namespace lapnav::render {

struct SceneVideo {
  core::CameraModel lens;  // the laparoscope's model, distortion included
  std::uint32_t fourcc = 0;
  VideoLayerOptions options;
};

struct SceneVolume {
  const core::Volume* volume = nullptr;  // read while the renderer is made, not kept
  TransferFunction transfer;
  VolumeLayerOptions options;
  int ray_spacing_px = 1;  // a ray every pixel, or every 2nd .. 8th across and down (volume_image.hpp)
};

// A tracked instrument, in CT coordinates (its pose composed with the registration).
struct ToolDrawing {
  Eigen::Vector3d tip_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d shaft_direction = Eigen::Vector3d::UnitZ();  // unit, from the tip up the shaft
  double shaft_mm = 100;                                       // how much of the shaft to draw
  std::optional<Eigen::Vector3d> nearest_mm;                   // the nearest structure's closest point
};

struct SceneLayers {
  std::optional<SceneVideo> video;
  std::optional<SceneVolume> volume;
  std::vector<LabelMesh> labels;  // none: no label layer
  std::optional<HudFont> hud;
};

class SceneRenderer {
 public:
  // `corrected` is the overlay's camera: the undistorted image's pinhole and size.
  static core::Result<SceneRenderer> create(const core::CameraModel& corrected, const SceneLayers& layers);

  // The next video frame (refused when the scene has no video).
  core::Status upload(const camera::Frame& frame);
  // Draws into the bound target (the corrected image's size): the video, and with a pose the
  // CT's layers over it; without one (no pose fit to use) the video alone. The HUD shows
  // `hud`, with its banner exactly when there was no pose, whatever hud.overlay_shown says.
  // The tools are drawn with the overlay (so never without a pose), and only by a scene with a
  // HUD.
  void draw(const std::optional<core::Pose>& T_camera_ct, const HudState& hud = {},
            std::span<const ToolDrawing> tools = {}) const;

  // Which of the overlay's layers the next draws show (the surgeon cycles them); all at first.
  void show(bool volume, bool labels, bool tools) { show_volume_ = volume, show_labels_ = labels, show_tools_ = tools; }

  // The screen while no video comes (the camera unplugged, the capture stalled): black, and the
  // HUD with its banner saying why (hud.hidden_because). Never the last frame: it would be stale.
  void draw_no_video(const HudState& hud) const;

  const core::CameraModel& camera() const { return camera_; }
  bool has_video() const { return video_.has_value(); }
  bool has_volume() const { return volume_.has_value(); }
  bool has_labels() const { return labels_.has_value(); }
  bool has_hud() const { return hud_.has_value(); }

 private:
  SceneRenderer() = default;
  void draw_layers(const std::optional<core::Pose>& T_camera_ct) const;
  void draw_tools(const core::Pose& T_camera_ct, std::span<const ToolDrawing> tools) const;
  core::CameraModel camera_;
  std::optional<VideoLayer> video_;
  std::optional<VolumeLayer> volume_;
  std::optional<VolumeImage> volume_image_;  // fewer rays than pixels
  std::optional<LabelLayer> labels_;
  std::optional<HudLayer> hud_;
  mutable HudState shown_;  // the state as drawn; kept, so that a frame copies into its strings' storage
  bool show_volume_ = true, show_labels_ = true, show_tools_ = true;
};

}  // namespace lapnav::render
