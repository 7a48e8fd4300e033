// Volume rendering on this machine's GL (llvmpipe on two cores here, no GPU):
//   frame rate for the thesis' volume sizes (fig. 4.9: 128x128x137, 256x256x64, 512x512x64,
//     512x512x135) at 768x576, 1280x720 and 1920x1080, emission-absorption with early ray
//     termination and empty-space skipping, without and with the video layer (YUYV, grid
//     undistortion N = 32) under it;
//   error against run time on the thesis' liver size (512x512x90) at 768x576: the ray step
//     swept, and the thesis' own 2D multi-texture slicing (sec. 3.4) with 1, 2 and 4 slices per
//     voxel, each image's RMS and largest difference (0..1 colour units) from a ray-cast
//     reference at an eighth of a voxel, next to the frame time and its ratio to ray casting at
//     one voxel, measured in the same run.
// The volumes are the simulated patient (sim/liver_phantom.hpp) on each grid, in HU. Writes
// build/reports/volume_render_fps.csv and volume_render_step.csv.
#include <linux/videodev2.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/io/png.hpp"
#include "lapnav/render/egl_context.hpp"
#include "lapnav/render/render_target.hpp"
#include "lapnav/render/sliced_volume_layer.hpp"
#include "lapnav/render/video_layer.hpp"
#include "lapnav/render/volume_layer.hpp"
#include "lapnav/sim/liver_phantom.hpp"
#ifdef LAPNAV_HAVE_VTK
#include "vtk_volume_baseline.hpp"
#endif

namespace core = lapnav::core;
namespace render = lapnav::render;
namespace sim = lapnav::sim;

namespace {

// The simulated patient (sim/liver_phantom.hpp) on an nx x ny x nz grid over its usual extent.
sim::LiverPhantom phantom(std::size_t nx, std::size_t ny, std::size_t nz) {
  sim::LiverPhantomOptions o;
  const Eigen::Vector3d extent = o.spacing_mm.cwiseProduct(
      Eigen::Vector3d(static_cast<double>(o.size[0]), static_cast<double>(o.size[1]), static_cast<double>(o.size[2])));
  o.size = {nx, ny, nz};
  o.spacing_mm =
      extent.cwiseQuotient(Eigen::Vector3d(static_cast<double>(nx), static_cast<double>(ny), static_cast<double>(nz)));
  return sim::make_liver_phantom(o);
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

// A laparoscope 250 mm in front of the liver, looking posterior (its x along L, y along I).
Camera laparoscope(std::uint32_t w, std::uint32_t h, const sim::LiverPhantom& p) {
  Camera c;
  c.model.width = w, c.model.height = h;
  c.model.fx = c.model.fy = 0.9 * w;
  c.model.cx = (w - 1) / 2.0, c.model.cy = (h - 1) / 2.0;
  c.model.k1 = -0.3, c.model.k2 = 0.1;
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d::UnitX();
  r.col(1) = -Eigen::Vector3d::UnitZ();
  r.col(2) = Eigen::Vector3d::UnitY();
  c.T_camera_ct = core::Pose{Eigen::Quaterniond(r), p.liver_centre_mm - Eigen::Vector3d(0, 250, 0)}.inverse();
  return c;
}

void clear() {
  glClearColor(0, 0, 0, 0);
  glClear(GL_COLOR_BUFFER_BIT);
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

// One renderer's images at each step along the ray (in voxels), each scored against its own
// image at the finest step and against the other renderer's.
struct Curve {
  struct Point {
    double step, ms;
    std::vector<float> rgb;
  };
  std::string renderer;
  std::vector<Point> points;  // the finest step first
};

std::vector<float> rgb_of(const std::vector<float>& rgba) {
  std::vector<float> rgb(rgba.size() / 4 * 3);
  for (std::size_t i = 0; i < rgba.size() / 4; ++i)
    for (int c = 0; c < 3; ++c) rgb[3 * i + c] = rgba[4 * i + c];
  return rgb;
}

struct Difference {
  double rms = 0, max = 0;
};

Difference difference(const std::vector<float>& a, const std::vector<float>& b) {
  double sum2 = 0, worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double d = std::abs(a[i] - b[i]);
    sum2 += d * d;
    worst = std::max(worst, d);
  }
  return {std::sqrt(sum2 / static_cast<double>(a.size())), worst};
}

// The time `c` takes at RMS error `rms` against its own finest image, interpolated log-log
// between its steps; NaN outside the errors it reached.
double ms_at_error(const Curve& c, double rms) {
  std::vector<double> errors;
  for (const Curve::Point& p : c.points) errors.push_back(difference(p.rgb, c.points[0].rgb).rms);
  for (std::size_t i = 1; i + 1 < c.points.size(); ++i) {
    const double e0 = errors[i], e1 = errors[i + 1];
    if (rms < std::min(e0, e1) || rms > std::max(e0, e1) || e0 <= 0 || e1 <= 0 || e0 == e1) continue;
    const double u = std::log(rms / e0) / std::log(e1 / e0);
    return std::exp(std::log(c.points[i].ms) + u * std::log(c.points[i + 1].ms / c.points[i].ms));
  }
  return NAN;
}

#ifdef LAPNAV_HAVE_VTK
// An RGB image (0..1, the top row first) as a PNG, to look at.
void write_image(const std::string& path, const std::vector<float>& rgb, std::uint32_t width, std::uint32_t height) {
  std::vector<std::uint8_t> bytes(rgb.size());
  for (std::size_t i = 0; i < rgb.size(); ++i)
    bytes[i] = static_cast<std::uint8_t>(std::lround(255 * std::clamp(rgb[i], 0.0f, 1.0f)));
  if (auto s = lapnav::io::write_png_rgb(path, width, height, bytes); !s)
    std::fprintf(stderr, "bench_volume_render: %s\n", s.error().message.c_str());
}

// VTK's GPU ray caster on the same volume, view and transfer function, at the same steps; our
// frame time over VTK's at equal RMS error, each against its own finest image.
int compare_with_vtk(const core::Volume& v, const Camera& cam, const core::CameraModel& corrected, double voxel,
                     const Curve& ours) {
  // On a thread of its own: a thread has one current context across EGL and GLX (libglvnd),
  // and this one's is the volume layer's.
  std::string why, renderer;
  Curve theirs{"VTK", {}};
  std::thread([&] {
    const auto vtk = lapnav::bench::VtkVolumeBaseline::create(v, abdomen(), corrected, cam.T_camera_ct, why);
    if (!vtk) return;
    for (const Curve::Point& p : ours.points) {
      lapnav::bench::VtkFrame f = vtk->render(p.step * voxel, 1);
      theirs.points.push_back({p.step, f.ms, std::move(f.rgb)});
    }
    renderer = vtk->renderer();
  }).join();
  if (theirs.points.empty()) {
    std::printf("\nVTK baseline: %s\n", why.c_str());
    return 0;
  }
  std::printf("\nVTK baseline: vtkGPUVolumeRayCastMapper on %s\n", renderer.c_str());
  write_image("build/reports/volume_render_lapnav.png", ours.points[0].rgb, corrected.width, corrected.height);
  write_image("build/reports/volume_render_vtk.png", theirs.points[0].rgb, corrected.width, corrected.height);
  std::FILE* csv = std::fopen("build/reports/volume_render_vtk.csv", "w");
  if (csv)
    std::fprintf(csv,
                 "renderer,step_voxels,rms_error,max_error,rms_to_other_reference,ms_per_frame,"
                 "ratio_to_vtk_at_equal_rms_error\n");
  std::printf("%-8s %-6s %10s %10s %12s %10s %10s\n", "renderer", "step", "RMS error", "max error", "RMS to other",
              "ms/frame", "x VTK");
  const Curve& vtk_curve = theirs;
  for (const auto& [curve, other] : {std::pair{&ours, &vtk_curve}, std::pair{&vtk_curve, &ours}}) {
    for (const Curve::Point& p : curve->points) {
      const Difference own = difference(p.rgb, curve->points[0].rgb);
      const double to_other = difference(p.rgb, other->points[0].rgb).rms;
      const double ratio = curve == &ours && own.rms > 0 ? p.ms / ms_at_error(theirs, own.rms) : NAN;
      std::printf("%-8s %-6.3g %10.5f %10.5f %12.5f %10.1f %10.2f\n", curve->renderer.c_str(), p.step, own.rms, own.max,
                  to_other, p.ms, ratio);
      if (csv)
        std::fprintf(csv, "%s,%.3f,%.6f,%.6f,%.6f,%.2f,%s\n", curve->renderer.c_str(), p.step, own.rms, own.max,
                     to_other, p.ms, std::isnan(ratio) ? "" : std::to_string(ratio).substr(0, 5).c_str());
    }
  }
  if (csv) std::fclose(csv);
  return 0;
}
#endif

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
    const sim::LiverPhantom p = phantom(s[0], s[1], s[2]);
    const core::Volume& v = p.ct;
    render::VolumeLayerOptions options;
    options.step_mm = v.geometry.spacing_mm.minCoeff();
    auto volume = render::VolumeLayer::create(v, abdomen(), options);
    if (!volume) {
      std::fprintf(stderr, "bench_volume_render: %s\n", volume.error().message.c_str());
      return 1;
    }
    for (const auto& image : images) {
      const Camera cam = laparoscope(image[0], image[1], p);
      const core::CameraModel corrected = core::pinhole_of(cam.model);
      auto target = render::RenderTarget::create(image[0], image[1]);
      auto video = render::VideoLayer::create(cam.model, corrected, V4L2_PIX_FMT_YUYV);
      if (!target || !video) return 1;
      std::vector<std::uint8_t> yuyv(std::size_t{image[0]} * image[1] * 2, 128);
      lapnav::camera::Frame frame;
      frame.fourcc = V4L2_PIX_FMT_YUYV, frame.width = image[0], frame.height = image[1],
      frame.bytesperline = image[0] * 2;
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
        std::printf("%-13s %4ux%-5u %-6s %10.1f %8.2f\n", name, image[0], image[1], with_video ? "yes" : "no", ms,
                    1000 / ms);
        if (fps) std::fprintf(fps, "%s,%u,%u,%d,%.2f,%.3f\n", name, image[0], image[1], with_video, ms, 1000 / ms);
      }
    }
  }
  if (fps) std::fclose(fps);

  // Error against run time: the ray step, and the thesis' 2D slicing, on the thesis' liver size
  // (512 x 512 x 90, sec. 8), against a ray-cast reference at an eighth of a voxel.
  const sim::LiverPhantom p = phantom(512, 512, 90);
  const core::Volume& v = p.ct;
  const Camera cam = laparoscope(768, 576, p);
  const core::CameraModel corrected = core::pinhole_of(cam.model);
  auto target = render::RenderTarget::create(768, 576, render::ColourFormat::rgba32f);
  if (!target) return 1;
  target.value().bind();
  const double voxel = v.geometry.spacing_mm.minCoeff();
  // Each image against the first (the reference); the ratios once the one-voxel frame time is known.
  struct Row {
    std::string method;
    double step, rms, worst, ms;
  };
  std::vector<Row> rows;
  std::vector<float> reference;
  std::vector<Curve::Point> ours;  // ray casting's images, for the VTK baseline
  const auto measure = [&](const std::string& method, double step, double ms) {
    const auto pixels = target.value().read_rgba32f();
    if (method == "ray casting") ours.push_back({step, ms, rgb_of(pixels)});
    if (reference.empty()) reference = pixels;
    const Difference d = difference(pixels, reference);
    rows.push_back({method, step, d.rms, d.max, ms});
  };
  for (const double fraction : {0.125, 0.25, 0.5, 1.0, 2.0, 4.0}) {
    render::VolumeLayerOptions options;
    options.step_mm = fraction * voxel;
    auto volume = render::VolumeLayer::create(v, abdomen(), options);
    if (!volume) return 1;
    measure("ray casting", fraction,
            frame_ms(
                [&] {
                  clear();
                  volume.value().draw(corrected, cam.T_camera_ct);
                },
                1));
  }
  // The slicer's step is the slices' spacing along their normal, in voxels of the stack's axis.
  for (const int per_voxel : {1, 2, 4}) {
    auto sliced = render::SlicedVolumeLayer::create(v, abdomen(), per_voxel);
    if (!sliced) return 1;
    measure("2D slicing", 1.0 / per_voxel,
            frame_ms(
                [&] {
                  clear();
                  sliced.value().draw(corrected, cam.T_camera_ct);
                },
                1));
  }
  const double one_voxel_ms = rows[3].ms;  // ray casting at one voxel
  std::FILE* steps = std::fopen("build/reports/volume_render_step.csv", "w");
  if (steps)
    std::fprintf(steps, "method,step_voxels,rms_error,max_error,ms_per_frame,ratio_to_one_voxel_ray_casting\n");
  std::printf("\n%-22s %10s %10s %10s %8s\n", "method", "RMS error", "max error", "ms/frame", "x 1-voxel");
  for (const Row& r : rows) {
    std::printf("%-12s %-9.3g %10.5f %10.5f %10.1f %8.2f\n", r.method.c_str(), r.step, r.rms, r.worst, r.ms,
                r.ms / one_voxel_ms);
    if (steps)
      std::fprintf(steps, "%s,%.3f,%.6f,%.6f,%.2f,%.3f\n", r.method.c_str(), r.step, r.rms, r.worst, r.ms,
                   r.ms / one_voxel_ms);
  }
  if (steps) std::fclose(steps);
#ifdef LAPNAV_HAVE_VTK
  return compare_with_vtk(v, cam, corrected, voxel, Curve{"lapnav", ours});
#else
  std::printf("\nVTK baseline: not built (scripts/setup-debian --bench installs libvtk9-dev)\n");
  return 0;
#endif
}
