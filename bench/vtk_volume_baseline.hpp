#pragma once
// The volume layer's peer: VTK's GPU ray caster (vtkGPUVolumeRayCastMapper) drawing the same
// volume, view and transfer function, for bench_volume_render's ratio at equal image error.
// The transfer function means the same in both: VTK's scalar opacity per unit distance of 1 mm
// is 1 - exp(-sigma), which VTK corrects to each step as the layer does (alpha = 1 - exp(-sigma
// step)), with both tables' entries at the same HU and interpolated linearly between them.
// VTK draws with desktop OpenGL through GLX (Debian's VTK has neither EGL nor OSMesa), so it
// needs an X display: scripts/bench runs this benchmark under xvfb-run, on the same Mesa.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/core/volume/volume.hpp"
#include "lapnav/render/volume_layer.hpp"

namespace lapnav::bench {

struct VtkFrame {
  std::vector<float> rgb;  // 0..1, the top row first, as the volume layer's render target reads
  double ms = 0;           // a frame, after one to warm up
};

class VtkVolumeBaseline {
 public:
  // Nothing when VTK cannot open a window here (no X display): the reason is in `why`.
  static std::unique_ptr<VtkVolumeBaseline> create(const core::Volume& ct, const render::TransferFunction& transfer,
                                                   const core::CameraModel& pinhole, const core::Pose& T_camera_ct,
                                                   std::string& why);
  ~VtkVolumeBaseline();
  VtkFrame render(double step_mm, int frames);
  std::string renderer() const;  // the GL renderer VTK draws with

 private:
  struct Pipeline;
  explicit VtkVolumeBaseline(std::unique_ptr<Pipeline> p);
  std::unique_ptr<Pipeline> p_;
};

}  // namespace lapnav::bench
