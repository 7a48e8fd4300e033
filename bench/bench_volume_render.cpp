// Volume rendering on this machine's GL (issue 7; llvmpipe on two cores here, no GPU):
//   frame rate for the thesis' volume sizes (fig. 4.9: 128x128x137, 256x256x64, 512x512x64,
//     512x512x135) at 768x576, 1280x720 and 1920x1080, emission-absorption with early ray
//     termination, without and with the video layer (YUYV, grid undistortion N = 32) under it;
//   error against run time: the ray step swept on the 256x256x64 volume at 768x576, each image's
//     RMS and largest difference (0..1 colour units) from a reference at an eighth of a voxel,
//     next to the frame time.
// The volumes are a synthetic abdomen-like phantom (soft tissue, a liver-sized ellipsoid with
// vessels, bone) in HU. Writes build/reports/volume_render_fps.csv and volume_render_step.csv.
#include <linux/videodev2.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>

#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/render/egl_context.hpp"
#include "lapnav/render/render_target.hpp"
#include "lapnav/render/video_layer.hpp"
#include "lapnav/render/volume_layer.hpp"

namespace core = lapnav::core;
namespace render = lapnav::render;

namespace {

// A body 320 x 240 x extent mm: tissue (40 HU) in an ellipse, a liver (60 HU) with vessels
// (200 HU), a spine (700 HU); air (-1000) outside.
core::Volume phantom(std::size_t nx, std::size_t ny, std::size_t nz) {
  core::VolumeGeometry g;
  g.size = {nx, ny, nz};
  g.spacing_mm = {320.0 / static_cast<double>(nx), 320.0 / static_cast<double>(ny), 200.0 / static_cast<double>(nz)};
  g.origin_mm = {-160, -160, -100};
  core::Volume v = core::Volume::zeros(g, core::VoxelType::int16);
  auto voxels = v.voxels<std::int16_t>();
  for (std::size_t k = 0; k < nz; ++k)
    for (std::size_t j = 0; j < ny; ++j)
      for (std::size_t i = 0; i < nx; ++i) {
        const Eigen::Vector3d p = g.physical(Eigen::Vector3d(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)));
        double hu = -1000;
        if (std::pow(p.x() / 150, 2) + std::pow(p.y() / 110, 2) < 1) hu = 40;
        if (std::pow((p.x() + 40) / 80, 2) + std::pow((p.y() + 20) / 60, 2) + std::pow(p.z() / 70, 2) < 1) {
          hu = 60;
          if (std::abs(std::sin(p.x() / 9) * std::sin(p.z() / 11)) > 0.93) hu = 200;  // vessels
        }
        if (std::pow((p.x()) / 20, 2) + std::pow((p.y() - 80) / 20, 2) < 1) hu = 700;
        voxels[g.linear(i, j, k)] = static_cast<std::int16_t>(hu);
      }
  return v;
}

// Tissue faint, vessels and bone bright and dense.
render::TransferFunction abdomen() {
  render::TransferFunction t;
  t.low = -200, t.high = 800;
  for (int i = 0; i < 256; ++i) {
    const double hu = t.low + (t.high - t.low) * i / 255.0;
    const float sigma = hu < 0 ? 0.0f : hu < 100 ? 0.002f : hu < 400 ? 0.05f : 0.2f;
    t.colour_sigma.emplace_back(hu > 400 ? 0.95f : 0.9f, hu > 150 ? 0.3f : 0.55f, hu > 150 ? 0.3f : 0.45f, sigma);
  }
  return t;
}

struct Camera {
  core::CameraModel model;
  core::Pose T_camera_ct;
};

// A laparoscope 250 mm above the body's centre, looking down (its x along L, y along S).
Camera laparoscope(std::uint32_t w, std::uint32_t h) {
  Camera c;
  c.model.width = w, c.model.height = h;
  c.model.fx = c.model.fy = 0.9 * w;
  c.model.cx = (w - 1) / 2.0, c.model.cy = (h - 1) / 2.0;
  c.model.k1 = -0.3, c.model.k2 = 0.1;
  Eigen::Matrix3d r;
  r << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // camera axes in CT: x = L, y = S, z = -P (towards the back)
  const Eigen::Quaterniond q_ct_camera(r);
  c.T_camera_ct = core::Pose{q_ct_camera, Eigen::Vector3d(0, -250, 0)}.inverse();
  return c;
}

// After one frame to warm up.
double frame_ms(const std::function<void()>& draw, int frames) {
  draw();
  glFinish();
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < frames; ++i) draw();
  glFinish();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() / frames;
}

}  // namespace

int main() {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // each line as it is measured: a run takes minutes
  ::setenv("LP_NUM_THREADS", "2", 0);
  auto context = render::EglContext::create_headless();
  if (!context) {
    std::fprintf(stderr, "bench_volume_render: %s\n", context.error().message.c_str());
    return 1;
  }
  std::printf("%s\n", context.value()->description().c_str());
  std::filesystem::create_directories("build/reports");
  std::FILE* fps = std::fopen("build/reports/volume_render_fps.csv", "w");
  if (fps) std::fprintf(fps, "volume,width,height,undistorted_video,ms_per_frame,fps\n");
  std::printf("%-13s %-10s %-6s %10s %8s\n", "volume", "image", "video", "ms/frame", "fps");
  const std::size_t sizes[][3] = {{128, 128, 137}, {256, 256, 64}, {512, 512, 64}, {512, 512, 135}};
  const std::uint32_t images[][2] = {{768, 576}, {1280, 720}, {1920, 1080}};
  for (const auto& s : sizes) {
    const core::Volume v = phantom(s[0], s[1], s[2]);
    render::VolumeLayerOptions options;
    options.step_mm = v.geometry.spacing_mm.minCoeff();
    auto volume = render::VolumeLayer::create(v, abdomen(), options);
    if (!volume) {
      std::fprintf(stderr, "bench_volume_render: %s\n", volume.error().message.c_str());
      return 1;
    }
    for (const auto& image : images) {
      const Camera cam = laparoscope(image[0], image[1]);
      const core::CameraModel corrected = core::pinhole_of(cam.model);
      auto target = render::RenderTarget::create(image[0], image[1]);
      auto video = render::VideoLayer::create(cam.model, corrected, V4L2_PIX_FMT_YUYV);
      if (!target || !video) return 1;
      std::vector<std::uint8_t> yuyv(std::size_t{image[0]} * image[1] * 2, 128);
      lapnav::camera::Frame frame;
      frame.fourcc = V4L2_PIX_FMT_YUYV, frame.width = image[0], frame.height = image[1], frame.bytesperline = image[0] * 2;
      frame.data = yuyv;
      target.value().bind();
      for (const bool with_video : {false, true}) {
        const double ms = frame_ms(
            [&] {
              glDisable(GL_BLEND);
              if (with_video) {
                (void)video.value().upload(frame);
                video.value().draw();
                glEnable(GL_BLEND);
                glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);  // premultiplied volume over the video
              }
              volume.value().draw(corrected, cam.T_camera_ct);
              glDisable(GL_BLEND);
            },
            1);
        char name[32];
        std::snprintf(name, sizeof name, "%zux%zux%zu", s[0], s[1], s[2]);
        std::printf("%-13s %4ux%-5u %-6s %10.1f %8.2f\n", name, image[0], image[1], with_video ? "yes" : "no", ms, 1000 / ms);
        if (fps) std::fprintf(fps, "%s,%u,%u,%d,%.2f,%.3f\n", name, image[0], image[1], with_video, ms, 1000 / ms);
      }
    }
  }
  if (fps) std::fclose(fps);

  // Error against run time: the ray step.
  const core::Volume v = phantom(256, 256, 64);
  const Camera cam = laparoscope(768, 576);
  const core::CameraModel corrected = core::pinhole_of(cam.model);
  auto target = render::RenderTarget::create(768, 576, render::ColourFormat::rgba32f);
  if (!target) return 1;
  const double voxel = v.geometry.spacing_mm.minCoeff();
  std::vector<float> reference;
  std::FILE* steps = std::fopen("build/reports/volume_render_step.csv", "w");
  if (steps) std::fprintf(steps, "step_voxels,step_mm,rms_error,max_error,ms_per_frame\n");
  std::printf("\n%-10s %10s %10s %10s\n", "step/voxel", "RMS error", "max error", "ms/frame");
  for (const double fraction : {0.125, 0.25, 0.5, 1.0, 2.0, 4.0}) {
    render::VolumeLayerOptions options;
    options.step_mm = fraction * voxel;
    auto volume = render::VolumeLayer::create(v, abdomen(), options);
    if (!volume) return 1;
    target.value().bind();
    const double ms = frame_ms([&] { volume.value().draw(corrected, cam.T_camera_ct); }, 1);
    const auto pixels = target.value().read_rgba32f();
    if (reference.empty()) reference = pixels;
    double sum2 = 0, worst = 0;
    for (std::size_t i = 0; i < pixels.size(); ++i) {
      const double d = std::abs(pixels[i] - reference[i]);
      sum2 += d * d;
      worst = std::max(worst, d);
    }
    const double rms = std::sqrt(sum2 / static_cast<double>(pixels.size()));
    std::printf("%-10.3f %10.5f %10.5f %10.1f\n", fraction, rms, worst, ms);
    if (steps) std::fprintf(steps, "%.3f,%.4f,%.6f,%.6f,%.2f\n", fraction, options.step_mm, rms, worst, ms);
  }
  if (steps) std::fclose(steps);
  return 0;
}
