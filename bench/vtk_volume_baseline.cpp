#include "vtk_volume_baseline.hpp"

#include <vtkCamera.h>
#include <vtkColorTransferFunction.h>
#include <vtkFloatArray.h>
#include <vtkGPUVolumeRayCastMapper.h>
#include <vtkImageData.h>
#include <vtkMatrix3x3.h>
#include <vtkNew.h>
#include <vtkPiecewiseFunction.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkVolume.h>
#include <vtkVolumeProperty.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>

namespace lapnav::bench {

struct VtkVolumeBaseline::Pipeline {
  vtkNew<vtkImageData> image;
  vtkNew<vtkGPUVolumeRayCastMapper> mapper;
  vtkNew<vtkVolume> volume;
  vtkNew<vtkRenderer> renderer;
  vtkNew<vtkRenderWindow> window;
  int width = 0, height = 0;
};

namespace {

template <class T>
void copy_voxels(const core::Volume& ct, vtkImageData& image, int vtk_type) {
  image.AllocateScalars(vtk_type, 1);
  const auto voxels = ct.voxels<T>();
  std::memcpy(image.GetScalarPointer(), voxels.data(), voxels.size_bytes());
}

}  // namespace

std::unique_ptr<VtkVolumeBaseline> VtkVolumeBaseline::create(const core::Volume& ct,
                                                             const render::TransferFunction& transfer,
                                                             const core::CameraModel& pinhole,
                                                             const core::Pose& T_camera_ct, std::string& why) {
  if (!std::getenv("DISPLAY")) {
    why = "VTK draws through GLX and there is no X display (run under xvfb-run)";
    return nullptr;
  }
  auto p = std::make_unique<Pipeline>();
  const core::VolumeGeometry& g = ct.geometry;
  p->image->SetDimensions(static_cast<int>(g.size[0]), static_cast<int>(g.size[1]), static_cast<int>(g.size[2]));
  p->image->SetSpacing(g.spacing_mm.data());
  p->image->SetOrigin(g.origin_mm.data());
  double direction[9];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) direction[3 * r + c] = g.direction(r, c);
  p->image->SetDirectionMatrix(direction);
  if (ct.type == core::VoxelType::int16) {
    copy_voxels<std::int16_t>(ct, *p->image, VTK_SHORT);
  } else if (ct.type == core::VoxelType::float32) {
    copy_voxels<float>(ct, *p->image, VTK_FLOAT);
  } else {
    why = "the VTK baseline takes int16 or float32 voxels, not " + std::string(core::voxel_type_name(ct.type));
    return nullptr;
  }

  // The layer's table: entry i at low + (high - low) i / (n - 1), linear between entries,
  // clamped beyond the ends (VTK's functions clamp by default).
  vtkNew<vtkColorTransferFunction> colour;
  vtkNew<vtkPiecewiseFunction> opacity;
  const std::size_t n = transfer.colour_sigma.size();
  for (std::size_t i = 0; i < n; ++i) {
    const double hu =
        transfer.low + (transfer.high - transfer.low) * static_cast<double>(i) / static_cast<double>(n - 1);
    const Eigen::Vector4f& e = transfer.colour_sigma[i];
    colour->AddRGBPoint(hu, e[0], e[1], e[2]);
    opacity->AddPoint(hu, 1.0 - std::exp(-static_cast<double>(e[3])));
  }
  vtkNew<vtkVolumeProperty> property;
  property->SetColor(colour);
  property->SetScalarOpacity(opacity);
  property->SetScalarOpacityUnitDistance(1.0);  // mm
  property->SetInterpolationTypeToLinear();
  property->ShadeOff();
  p->mapper->SetInputData(p->image);
  p->mapper->SetAutoAdjustSampleDistances(0);
  p->mapper->SetUseJittering(0);
  p->volume->SetMapper(p->mapper);
  p->volume->SetProperty(property);
  p->renderer->AddVolume(p->volume);
  p->renderer->SetBackground(0, 0, 0);

  // The pinhole camera: its centre, optical axis (+z) and image up (-y) in the CT's frame.
  const core::Pose T_ct_camera = T_camera_ct.inverse();
  const Eigen::Matrix3d axes = T_ct_camera.rotation.toRotationMatrix();
  const Eigen::Vector3d centre = T_ct_camera.translation_mm, ahead = centre + 100 * axes.col(2), up = -axes.col(1);
  vtkCamera* camera = p->renderer->GetActiveCamera();
  camera->SetPosition(centre.data());
  camera->SetFocalPoint(ahead.data());
  camera->SetViewUp(up.data());
  camera->SetViewAngle(2 * std::atan(0.5 * pinhole.height / pinhole.fy) * 180 / M_PI);
  // VTK's principal point is the window's centre; the pinhole's may lie off it.
  camera->SetWindowCenter(1 - 2 * (pinhole.cx + 0.5) / pinhole.width, 2 * (pinhole.cy + 0.5) / pinhole.height - 1);
  p->width = static_cast<int>(pinhole.width), p->height = static_cast<int>(pinhole.height);
  p->window->SetOffScreenRendering(1);
  p->window->SetSize(p->width, p->height);
  p->window->AddRenderer(p->renderer);
  p->renderer->ResetCameraClippingRange();
  return std::unique_ptr<VtkVolumeBaseline>(new VtkVolumeBaseline(std::move(p)));
}

VtkVolumeBaseline::VtkVolumeBaseline(std::unique_ptr<Pipeline> p) : p_(std::move(p)) {}
VtkVolumeBaseline::~VtkVolumeBaseline() = default;

VtkFrame VtkVolumeBaseline::render(double step_mm, int frames) {
  p_->mapper->SetSampleDistance(static_cast<float>(step_mm));
  p_->renderer->ResetCameraClippingRange();
  p_->window->Render();
  p_->window->WaitForCompletion();
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < frames; ++i) {
    p_->volume->Modified();  // each frame drawn anew, not taken from a cache
    p_->window->Render();
  }
  p_->window->WaitForCompletion();
  VtkFrame f;
  f.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() / frames;
  vtkNew<vtkFloatArray> rgba;
  p_->window->GetRGBAPixelData(0, 0, p_->width - 1, p_->height - 1, 0, rgba);
  const std::size_t w = static_cast<std::size_t>(p_->width), h = static_cast<std::size_t>(p_->height);
  f.rgb.resize(w * h * 3);
  for (std::size_t y = 0; y < h; ++y)  // VTK reads the bottom row first
    for (std::size_t x = 0; x < w; ++x)
      for (std::size_t c = 0; c < 3; ++c)
        f.rgb[((h - 1 - y) * w + x) * 3 + c] = rgba->GetValue(static_cast<vtkIdType>((y * w + x) * 4 + c));
  return f;
}

std::string VtkVolumeBaseline::renderer() const {
  const std::string report = p_->window->ReportCapabilities();
  const std::string key = "OpenGL renderer string:";
  const auto at = report.find(key);
  if (at == std::string::npos) return "unknown";
  const auto begin = report.find_first_not_of(' ', at + key.size());
  return report.substr(begin, report.find('\n', begin) - begin);
}

}  // namespace lapnav::bench
