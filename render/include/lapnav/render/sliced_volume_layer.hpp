#pragma once
// The thesis' own volume rendering (sec. 3.4, fig. 3.4), kept as a comparison for the ray caster
// (volume_layer.hpp): 2D multi-texturing. The volume is stored three times, as stacks of 2D
// slices along each index axis (here 2D texture arrays); each frame draws the stack whose axis
// is nearest the viewing direction, back to front, blended "over". Between two stored slices
// S_i and S_i+1, `slices_per_voxel - 1` intermediate slices are interpolated in the fragment
// shader (eq. 3.1),  S_i+alpha = (1 - alpha) S_i + alpha S_i+1,  which with the slices' own
// bilinear filtering is trilinear interpolation. Each slice's fragment is classified by the
// transfer function and given the opacity of the ray's path to the next slice,
// alpha = 1 - exp(-sigma d / |cos theta|),  d the slices' spacing and theta the angle between the
// ray and the slices' normal, so that the result approaches the ray caster's emission-absorption
// (without shading, early termination or empty-space skipping, which the thesis' method does
// not have). Output is premultiplied, like the ray caster's.
#include <array>

#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/core/volume/volume.hpp"
#include "lapnav/render/gl_objects.hpp"
#include "lapnav/render/volume_layer.hpp"

namespace lapnav::render {

class SlicedVolumeLayer {
 public:
  static core::Result<SlicedVolumeLayer> create(const core::Volume& volume, const TransferFunction& transfer,
                                                int slices_per_voxel = 2);
  // Draws into the bound target (its viewport the camera's image), blending over what is there.
  void draw(const core::CameraModel& camera, const core::Pose& T_camera_ct) const;
  // The stack the camera at T_camera_ct is drawn with: the index axis nearest its view of the
  // volume's centre.
  int axis_for(const core::Pose& T_camera_ct) const;

 private:
  SlicedVolumeLayer() = default;
  core::VolumeGeometry geometry_;
  int slices_per_voxel_ = 2;
  std::array<GlObject, 3> stacks_;  // slices across index axis 0, 1, 2
  GlObject transfer_, program_;
};

}  // namespace lapnav::render
