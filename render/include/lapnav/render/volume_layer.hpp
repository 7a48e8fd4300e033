#pragma once
// Direct volume rendering of the CT (thesis sec. 3.1): GL ES 3 ray casting through a 3D
// texture of the volume (32-bit float, so 16-bit CT values stay exact), from the camera of
// camera_projection.hpp: each pixel's ray leaves the camera centre through the pixel (the
// pinhole's inverse, eq. 4.5), is clipped to the volume's box and sampled every `step_mm`.
//   emission-absorption: a transfer function over the value gives colour and extinction sigma
//     (1/mm); front to back, alpha_i = 1 - exp(-sigma step), C += (1 - A) alpha_i c,
//     A += (1 - A) alpha_i, each sample at the middle of its step (the last step as long as
//     the box leaves it), stopped once A reaches `termination` (early ray termination);
//   maximum intensity: the largest value along the ray, through the transfer function's colour,
//     opaque where the function's sigma is non-zero;
//   isosurface (non-polygonal): the first point where the ray crosses `iso_value`, found
//     between two samples by bisection, opaque, in the transfer function's colour at that value.
// Shading (isosurface always, emission-absorption when asked): Phong's with a headlight
// (shader_parts.hpp), n the value's gradient by central differences.
// Empty space is skipped (thesis sec. 6.2.5, there a pruned octree; here one level of blocks,
// which a fragment shader walks without a stack): each block of voxels (about as long in mm
// along each axis, empty_space.hpp) keeps the minimum and maximum of its voxels and their
// one-voxel apron (all that trilinear interpolation inside it reads), and is clear when the
// transfer function's extinction is zero over that range; a ray sample in a clear block leaps
// past all the clear blocks its block's distance map says lie onwards along the ray to the
// first sample beyond. Skipped samples would have added nothing, so the image is the same.
// Output is premultiplied colour and alpha, to be blended over the video, and, in a target with
// a depth buffer, a depth for the layers drawn after it (the label meshes) to be hidden by: where
// the ray's opacity reaches 1/2 (emission-absorption), the isosurface's hit, nothing for MIP
// (the overlay's clip planes, camera_projection.hpp).
#include <cstdint>
#include <optional>
#include <vector>

#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/core/volume/labels.hpp"
#include "lapnav/core/volume/volume.hpp"
#include "lapnav/render/gl_objects.hpp"

namespace lapnav::render {

enum class Compositing { emission_absorption, maximum_intensity, isosurface };  // the shader's mode numbers

// Colour and extinction at evenly spaced values from `low` to `high` (clamped beyond).
struct TransferFunction {
  double low = -1000, high = 3000;
  std::vector<Eigen::Vector4f> colour_sigma;  // r, g, b in 0..1; sigma in 1/mm
};

struct VolumeLayerOptions {
  Compositing compositing = Compositing::emission_absorption;
  double step_mm = 0.5;
  double termination = 0.99;  // early ray termination at this opacity
  double iso_value = 0;       // isosurface
  bool shading = false;       // emission-absorption
  // Emission-absorption: empty-space skipping over blocks about this long along each axis
  // (empty_space.hpp; 0: none). Smaller blocks skip more closely and cost more memory (8 bytes
  // a block) and setup; larger ones skip less. The default is the fastest block size on the
  // liver scene's vessels (docs/performance.md "Rendering", the block size's table).
  double block_mm = 1.5;
  // Only these voxels are drawn (a scene's: the bounding box of the labels it shows).
  std::optional<core::IndexBox> clip;
};

class VolumeLayer {
 public:
  static core::Result<VolumeLayer> create(const core::Volume& volume, const TransferFunction& transfer,
                                          const VolumeLayerOptions& options = {});
  // Draws into the bound target (its viewport the camera's image) for the camera at T_camera_ct.
  void draw(const core::CameraModel& camera, const core::Pose& T_camera_ct) const;
  // Isosurface: the surface point each pixel's ray hits (CT mm in red, green, blue of a float
  // target; alpha 1 where it hits), to be measured.
  void draw_hit_positions(const core::CameraModel& camera, const core::Pose& T_camera_ct) const;

 private:
  VolumeLayer() = default;
  void draw(const core::CameraModel& camera, const core::Pose& T_camera_ct, bool hit_positions) const;
  core::VolumeGeometry geometry_;
  VolumeLayerOptions options_;
  GlObject volume_, transfer_, block_distance_, program_;
};

}  // namespace lapnav::render
