#pragma once
// The volume layer with fewer rays than pixels (llvmpipe casts a ray for each of
// 768x576 pixels at about 5 fps): one ray every `spacing` pixels across and down, cast into an
// image of its own for the coarser pixel grid of the same camera (the focal lengths over
// `spacing`, the principal point moved with the pixels' edges), then spread over the overlay:
// the rays' premultiplied colour bilinearly, blended over what is drawn, and their depth (where
// the volume hides the labels) from the nearest ray. The price is detail, which
// bench_liver_scene measures against the time (VTK's volume mappers call this knob the image
// sample distance).
#include <cstdint>
#include <optional>

#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/core/result.hpp"
#include "lapnav/render/gl_objects.hpp"
#include "lapnav/render/render_target.hpp"
#include "lapnav/render/volume_layer.hpp"

namespace lapnav::render {

class VolumeImage {
 public:
  static constexpr int max_spacing_px = 8;
  // `overlay` is the pinhole the scene draws for; spacing 2 .. max_spacing_px.
  static core::Result<VolumeImage> create(const core::CameraModel& overlay, int spacing_px);

  // Casts `volume`'s rays at T_camera_ct and spreads them over the bound target, which has the
  // overlay's size (its depth too, where it has a depth buffer).
  void draw(const VolumeLayer& volume, const core::Pose& T_camera_ct) const;

  const core::CameraModel& ray_camera() const { return rays_; }  // the coarser grid's

 private:
  VolumeImage() = default;
  core::CameraModel rays_;
  int spacing_ = 1;
  std::uint32_t width_ = 0, height_ = 0;  // the overlay's
  std::optional<RenderTarget> image_;
  GlObject program_;
};

}  // namespace lapnav::render
