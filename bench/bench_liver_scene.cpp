// The liver scene on this machine's GL (llvmpipe on two cores here, no GPU): the
// simulated patient (sim/liver_phantom.hpp, 512 x 512 x 90) with its label layers (liver,
// portal and hepatic veins, tumour) and its CT's contrast-filled vessels by ray casting,
// clipped to the liver's box, with empty-space skipping, over YUYV video.
//   frame rate at 768x576, 1280x720 and 1920x1080, the video with and without distortion
//     correction (grid N = 32, or a lens without distortion), for labels alone and for labels
//     and volume; each as a ratio to the frame time of the video alone, measured beside it;
//   error against run time at 768x576: the volume cropped to the labels' box or not (image
//     difference from the whole CT), the skipping block size (image difference from no
//     skipping, which should be nil) and the label meshes' triangle budget (image difference
//     from the full meshes), the volume's rays' spacing (image difference from a ray a pixel,
//     render/volume_image.hpp) and their step (from a quarter of a voxel), each next to its
//     frame time;
//   the simulated laparoscope's picture (sim/scene_camera.hpp), which shares the two cores with
//     the unit in `lapnav run`: its wall and CPU time a frame (painted and encoded as YUYV) for
//     its triangle budget, x the 40 ms frame period, and its difference from 60000 triangles'.
// Writes build/reports/liver_scene_fps.csv, liver_volume_crop.csv, liver_block_size.csv and
// liver_block_size_coarse.csv (lapnav run's coarse phantom), liver_ray_spacing.csv,
// liver_ray_step.csv, liver_mesh_budget.csv and scene_camera_cost.csv.
#include <linux/videodev2.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <functional>
#include <string>

#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/core/volume/label_surface.hpp"
#include "lapnav/render/egl_context.hpp"
#include "lapnav/render/render_target.hpp"
#include "lapnav/render/scene.hpp"
#include "lapnav/sim/liver_phantom.hpp"
#include "lapnav/sim/scene_camera.hpp"
#include "lapnav/sim/test_pattern.hpp"

namespace core = lapnav::core;
namespace render = lapnav::render;
namespace sim = lapnav::sim;

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// Every thread's, llvmpipe's included.
double process_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

std::vector<render::LabelMesh> label_meshes(const sim::LiverPhantom& p, std::size_t budget) {
  std::vector<render::LabelMesh> meshes;
  for (const core::Label& l : p.table.labels) {
    core::LabelSurfaceOptions o;
    o.triangle_budget = budget;
    auto s = core::label_surface(p.labels, l.value, o);
    if (!s) {
      std::fprintf(stderr, "bench_liver_scene: %s\n", s.error().message.c_str());
      std::exit(1);
    }
    meshes.push_back({std::move(s.value().mesh), Eigen::Vector3f(l.colour[0], l.colour[1], l.colour[2]) / 255.0f,
                      static_cast<float>(l.opacity)});
  }
  return meshes;
}

// Contrast-filled vessels (140..220 HU) in red; everything else clear.
render::SceneVolume vessels(const sim::LiverPhantom& p, double block_mm) {
  render::SceneVolume v;
  v.volume = &p.ct;
  v.transfer.low = -200, v.transfer.high = 400;
  for (int hu = -200; hu <= 400; hu += 10)
    v.transfer.colour_sigma.emplace_back(0.9f, 0.3f, 0.3f, hu >= 140 && hu <= 220 ? 0.2f : 0.0f);
  v.options.step_mm = p.ct.geometry.spacing_mm.minCoeff();
  v.options.block_mm = block_mm;
  const std::uint16_t shown[] = {sim::liver, sim::portal_vein, sim::hepatic_vein, sim::tumour};
  v.options.clip = core::label_bounds(p.labels, shown);
  return v;
}

// A laparoscope 150 mm in front of the liver, looking posterior (image right: the patient's left).
core::Pose T_camera_ct(const sim::LiverPhantom& p) {
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d::UnitX();
  r.col(1) = -Eigen::Vector3d::UnitZ();
  r.col(2) = Eigen::Vector3d::UnitY();
  return core::Pose{Eigen::Quaterniond(r), p.liver_centre_mm - Eigen::Vector3d(0, 150, 0)}.inverse();
}

core::CameraModel lens(std::uint32_t w, std::uint32_t h, bool distorted) {
  core::CameraModel c;
  c.width = w, c.height = h;
  c.fx = c.fy = 0.9 * w;
  c.cx = (w - 1) / 2.0, c.cy = (h - 1) / 2.0;
  if (distorted) c.k1 = -0.3, c.k2 = 0.1;
  return c;
}

struct Video {
  std::vector<std::uint8_t> yuyv;
  lapnav::camera::Frame frame;
  Video(std::uint32_t w, std::uint32_t h) : yuyv(std::size_t{w} * h * 2, 128) {
    frame.fourcc = V4L2_PIX_FMT_YUYV, frame.width = w, frame.height = h, frame.bytesperline = w * 2;
    frame.data = yuyv;
  }
};

// Two frames to warm up (llvmpipe compiles shader variants as it meets them), then the mean of
// `frames`, each uploading the video frame and drawing.
double frame_ms(render::SceneRenderer& scene, const Video& video, const std::optional<core::Pose>& pose, int frames) {
  const auto once = [&] {
    if (scene.has_video()) (void)scene.upload(video.frame);
    scene.draw(pose);
  };
  once();
  once();
  glFinish();
  const auto start = Clock::now();
  for (int i = 0; i < frames; ++i) once();
  glFinish();
  return 1000 * seconds_since(start) / frames;
}

struct Difference {
  double rms = 0, max = 0;
};
Difference difference(const std::vector<float>& a, const std::vector<float>& b) {
  Difference d;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double e = std::abs(a[i] - b[i]);
    d.rms += e * e;
    d.max = std::max(d.max, e);
  }
  d.rms = std::sqrt(d.rms / static_cast<double>(a.size()));
  return d;
}

render::SceneRenderer make_scene(const core::CameraModel& corrected, const render::SceneLayers& layers) {
  auto scene = render::SceneRenderer::create(corrected, layers);
  if (!scene) {
    std::fprintf(stderr, "bench_liver_scene: %s\n", scene.error().message.c_str());
    std::exit(1);
  }
  return std::move(scene.value());
}

}  // namespace

int main() {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  ::setenv("LP_NUM_THREADS", "2", 0);
  auto context = render::EglContext::create_headless();
  if (!context) {
    std::fprintf(stderr, "bench_liver_scene: %s\n", context.error().message.c_str());
    return 1;
  }
  std::printf("%s\n", context.value()->description().c_str());
  auto start = Clock::now();
  const sim::LiverPhantom phantom = sim::make_liver_phantom();
  std::printf("phantom 512x512x90: %.2f s\n", seconds_since(start));
  start = Clock::now();
  const std::size_t budget = 20000;  // per label: the budget sweep below shows its price (RMS 0.004)
  const std::vector<render::LabelMesh> meshes = label_meshes(phantom, budget);
  std::size_t triangles = 0;
  for (const auto& m : meshes) triangles += m.mesh.triangle_count();
  std::printf("label meshes (budget %zu each): %zu triangles in %.2f s\n", budget, triangles, seconds_since(start));
  const core::Pose pose = T_camera_ct(phantom);
  const double lapnav_block = render::VolumeLayerOptions{}.block_mm;  // the skipping blocks lapnav run casts with
  std::filesystem::create_directories("build/reports");

  std::FILE* fps = std::fopen("build/reports/liver_scene_fps.csv", "w");
  if (fps) std::fprintf(fps, "width,height,distortion_correction,layers,ms_per_frame,fps,ratio_to_video_alone\n");
  std::printf("\n%-10s %-10s %-15s %10s %7s %14s\n", "image", "corrected", "layers", "ms/frame", "fps",
              "x video alone");
  const std::uint32_t images[][2] = {{768, 576}, {1280, 720}, {1920, 1080}};
  for (const auto& image : images) {
    const Video video(image[0], image[1]);
    for (const bool distorted : {false, true}) {
      const core::CameraModel lens_model = lens(image[0], image[1], distorted);
      const core::CameraModel corrected = core::pinhole_of(lens_model);
      auto target = render::RenderTarget::create(image[0], image[1]);
      if (!target) return 1;
      target.value().bind();
      render::SceneLayers layers;
      layers.video = render::SceneVideo{lens_model, V4L2_PIX_FMT_YUYV, {}};
      if (!distorted) layers.video->options.grid_n = 1;  // no correction: one textured quad
      render::SceneRenderer video_alone = make_scene(corrected, layers);
      const double baseline = frame_ms(video_alone, video, std::nullopt, 5);
      layers.labels = meshes;
      render::SceneRenderer labelled = make_scene(corrected, layers);
      layers.volume = vessels(phantom, lapnav_block);
      render::SceneRenderer full = make_scene(corrected, layers);
      const struct {
        const char* name;
        render::SceneRenderer* scene;
        int frames;
      } runs[] = {{"video", &video_alone, 5}, {"labels", &labelled, 5}, {"labels+volume", &full, 1}};
      for (const auto& run : runs) {
        const double ms = run.scene == &video_alone ? baseline : frame_ms(*run.scene, video, pose, run.frames);
        std::printf("%4ux%-5u %-10s %-15s %10.1f %7.2f %14.1f\n", image[0], image[1], distorted ? "yes" : "no",
                    run.name, ms, 1000 / ms, ms / baseline);
        if (fps)
          std::fprintf(fps, "%u,%u,%d,%s,%.2f,%.3f,%.2f\n", image[0], image[1], distorted, run.name, ms, 1000 / ms,
                       ms / baseline);
      }
    }
  }
  if (fps) std::fclose(fps);

  // Error against run time at 768x576, into a float target.
  const core::CameraModel corrected = core::pinhole_of(lens(768, 576, true));
  auto target = render::RenderTarget::create(768, 576, render::ColourFormat::rgba32f);
  if (!target) return 1;
  target.value().bind();
  const Video video(768, 576);
  const auto measure = [&](const render::SceneLayers& layers, int frames, const core::Pose& at) {
    render::SceneRenderer scene = make_scene(corrected, layers);
    const double ms = frame_ms(scene, video, at, frames);
    return std::make_pair(ms, target.value().read_rgba32f());
  };

  // Each knob's settings, each image against the first setting's.
  const auto error_table = [&](const char* name, const char* key, const char* title,
                               std::initializer_list<double> settings,
                               const std::function<render::SceneLayers(double)>& layers_for, const core::Pose& at) {
    std::FILE* csv = std::fopen((std::string("build/reports/") + name + ".csv").c_str(), "w");
    if (csv) std::fprintf(csv, "%s,rms_error,max_error,ms_per_frame,ratio_to_first\n", key);
    std::printf("\n%s\n%-22s %10s %10s %10s %12s\n", title, key, "RMS error", "max error", "ms/frame", "x first");
    std::vector<float> first;
    double first_ms = 0;
    for (const double setting : settings) {
      const auto [ms, pixels] = measure(layers_for(setting), 5, at);
      if (first.empty()) first = pixels, first_ms = ms;
      const Difference d = difference(pixels, first);
      std::printf("%-22g %10.3g %10.3g %10.1f %12.2f\n", setting, d.rms, d.max, ms, ms / first_ms);
      if (csv) std::fprintf(csv, "%g,%.3g,%.3g,%.2f,%.3f\n", setting, d.rms, d.max, ms, ms / first_ms);
    }
    if (csv) std::fclose(csv);
  };
  const auto volume_only = [&](const sim::LiverPhantom& of, double block, double step_mm, int ray_spacing,
                               bool cropped = true) {
    render::SceneLayers layers;
    layers.volume = vessels(of, block);
    if (step_mm > 0) layers.volume->options.step_mm = step_mm;
    layers.volume->ray_spacing_px = ray_spacing;
    if (!cropped) layers.volume->options.clip.reset();
    return layers;
  };
  // What the crop takes away is what lies outside the box: the image changes there on purpose.
  error_table(
      "liver_volume_crop", "cropped",
      "the volume cropped to the liver's labels' box (patient.volume_crop; 0: the whole CT)", {0, 1},
      [&](double c) { return volume_only(phantom, lapnav_block, 0, 1, c > 0); }, pose);
  const double mean_spacing = phantom.ct.geometry.spacing_mm.mean();
  // The blocks' length in mm: on this phantom's 0.7 x 0.7 x 2.5 mm voxels, 1.5 is 2 x 2 x 1 of
  // them; on lapnav run's (world.phantom: coarse, 2 x 2 x 2.5 mm), 1 x 1 x 1.
  const sim::LiverPhantom coarse = sim::make_liver_phantom(sim::LiverPhantomOptions::coarse());
  struct BlockTable {
    const sim::LiverPhantom* of;
    const char *name, *title;
  };
  for (const BlockTable& t : {BlockTable{&phantom, "liver_block_size",
                                         "empty-space skipping's block, mm (0: none; the image should not change)"},
                              BlockTable{&coarse, "liver_block_size_coarse",
                                         "the same on lapnav run's coarse phantom (2 x 2 x 2.5 mm voxels)"}})
    error_table(
        t.name, "block_mm", t.title, {0, 0.7, 1.5, 3, 6, 12}, [&](double b) { return volume_only(*t.of, b, 0, 1); },
        T_camera_ct(*t.of));
  error_table(
      "liver_ray_spacing", "ray_spacing_px", "pixels between the volume's rays, across and down", {1, 2, 3, 4, 6, 8},
      [&](double s) { return volume_only(phantom, lapnav_block, 0, static_cast<int>(s)); }, pose);
  char step_title[96];
  std::snprintf(step_title, sizeof step_title,
                "the rays' step, in mean voxel spacings (%.2f mm; lapnav run steps half)", mean_spacing);
  error_table(
      "liver_ray_step", "step_of_mean_spacing", step_title, {0.25, 0.5, 1.0, 2.0},
      [&](double f) { return volume_only(phantom, lapnav_block, f * mean_spacing, 1); }, pose);

  std::FILE* budgets = std::fopen("build/reports/liver_mesh_budget.csv", "w");
  if (budgets)
    std::fprintf(budgets,
                 "budget_per_label,triangles,rms_error,max_error,ms_per_frame,ratio_to_full_mesh,mesh_seconds\n");
  std::vector<float> reference;
  std::printf("\n%-12s %10s %10s %10s %10s %12s %8s\n", "budget", "triangles", "RMS error", "max error", "ms/frame",
              "x full mesh", "mesh s");
  double full_ms = 0;
  for (const std::size_t b : {std::size_t{0}, std::size_t{200000}, std::size_t{60000}, std::size_t{20000},
                              std::size_t{5000}, std::size_t{1000}}) {
    start = Clock::now();
    render::SceneLayers layers;
    layers.labels = label_meshes(phantom, b);
    const double mesh_seconds = seconds_since(start);
    std::size_t n = 0;
    for (const auto& m : layers.labels) n += m.mesh.triangle_count();
    const auto [ms, pixels] = measure(layers, 3, pose);
    if (reference.empty()) reference = pixels, full_ms = ms;
    const Difference d = difference(pixels, reference);
    std::printf("%-12zu %10zu %10.4f %10.4f %10.1f %12.2f %8.2f\n", b, n, d.rms, d.max, ms, ms / full_ms, mesh_seconds);
    if (budgets)
      std::fprintf(budgets, "%zu,%zu,%.6f,%.6f,%.2f,%.3f,%.3f\n", b, n, d.rms, d.max, ms, ms / full_ms, mesh_seconds);
  }
  if (budgets) std::fclose(budgets);

  // Each camera with the same noise seed draws the same noise for its frames: the pictures'
  // difference is the mesh's.
  std::FILE* camera = std::fopen("build/reports/scene_camera_cost.csv", "w");
  if (camera) std::fprintf(camera, "triangle_budget,rms_levels,max_levels,wall_ms,cpu_ms,wall_ratio_to_frame_period\n");
  std::printf("\nsimulated laparoscope, 768x576 YUYV (lapnav run draws 6000)\n%-12s %10s %10s %10s %10s %12s\n",
              "budget", "RMS level", "max level", "wall ms", "CPU ms", "x 40 ms");
  const core::CameraModel laparoscope = lens(768, 576, true);
  v4l2_pix_format yuyv{};
  yuyv.width = 768, yuyv.height = 576, yuyv.pixelformat = V4L2_PIX_FMT_YUYV, yuyv.bytesperline = 768 * 2,
  yuyv.sizeimage = 768 * 576 * 2;
  std::vector<std::uint8_t> card_buffer(yuyv.sizeimage);
  std::vector<float> finest;
  for (const std::size_t b : {std::size_t{60000}, std::size_t{20000}, std::size_t{6000}, std::size_t{2000}}) {
    auto scope = sim::SceneCamera::create(phantom, laparoscope, {.triangle_budget = b});
    if (!scope) {
      std::fprintf(stderr, "bench_liver_scene: %s\n", scope.error().message.c_str());
      return 1;
    }
    const auto paint = [&] { sim::encode_rgb(scope.value().render_rgb(pose), yuyv, card_buffer); };
    paint();
    paint();
    const int frames = 20;
    const double cpu_start = process_cpu_ms();
    const auto wall_start = Clock::now();
    for (int i = 0; i < frames; ++i) paint();
    const double wall_ms = 1000 * seconds_since(wall_start) / frames, cpu_ms = (process_cpu_ms() - cpu_start) / frames;
    const std::vector<std::uint8_t>& rgb = scope.value().render_rgb(pose);
    const std::vector<float> picture(rgb.begin(), rgb.end());
    if (finest.empty()) finest = picture;
    const Difference d = difference(picture, finest);
    std::printf("%-12zu %10.2f %10.0f %10.1f %10.1f %12.2f\n", b, d.rms, d.max, wall_ms, cpu_ms, wall_ms / 40);
    if (camera) std::fprintf(camera, "%zu,%.3f,%.0f,%.2f,%.2f,%.3f\n", b, d.rms, d.max, wall_ms, cpu_ms, wall_ms / 40);
  }
  if (camera) std::fclose(camera);
  return 0;
}
