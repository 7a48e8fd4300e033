// Calibration error against run time and against data (docs/testing.md "Error against run
// time"), on simulated ground truth (sim/calibration_scenes.hpp):
//   hand-eye: rotation and translation error of X and the time per solve, for lapnav (the
//     refined result, and each of its closed forms) and OpenCV's five methods, against the
//     tracker's angular noise and against the rotation span of the stations, 20 sets a point;
//     And on stations seen through the lens (features with 0.2 px noise): the closure
//     refinement against the refinement on reprojection error, error and time, against the
//     tracker's noise (the "pixels" sweep);
//   camera: focal-length and principal-point error and the time per calibration against the
//     number of views and the detection noise, 10 sets a point, for the standard model on the
//     PAL lens and the fisheye model on the fisheye lens.
//   undistortion: the grid-of-quads approximation's error against the number of quads.
// Writes build/reports/handeye_error.csv, camera_calibration_error.csv and
// undistortion_grid_error.csv; times
// are also given as ratios to OpenCV's Tsai (hand-eye) measured in the same run.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numbers>
#include <string>

#include "lapnav/core/calib/hand_eye_opencv.hpp"
#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/sim/calibration_scenes.hpp"
#include "lapnav/sim/calibration_target.hpp"

namespace core = lapnav::core;
namespace calib = lapnav::core::calib;
namespace sim = lapnav::sim;

namespace {
constexpr double kDeg = 180 / std::numbers::pi;
using Clock = std::chrono::steady_clock;

struct Sum {
  double deg = 0, mm = 0, us = 0;
  int n = 0;
};

void add(Sum& s, const core::Pose& x, const core::Pose& truth, double us) {
  s.deg += core::rotation_distance_rad(x, truth) * kDeg;
  s.mm += core::translation_distance_mm(x, truth);
  s.us += us;
  ++s.n;
}

double since_us(Clock::time_point t0) { return std::chrono::duration<double, std::micro>(Clock::now() - t0).count(); }

// One point of a sweep: every method on the same 20 data sets.
std::map<std::string, Sum> hand_eye_point(double noise_deg, double span_deg) {
  const sim::HandEyeWorld world;
  calib::HandEyeNoise noise;
  noise.tracker_deg = noise_deg;
  std::map<std::string, Sum> sums;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const auto s = sim::simulated_hand_eye_stations(world, 15, noise, seed, span_deg);
    auto t0 = Clock::now();
    auto c = calib::calibrate_hand_eye(s, {.noise = noise, .bootstrap = 0});
    const double us = since_us(t0);
    if (c) add(sums["lapnav"], c.value().T_sensor_camera, world.T_sensor_camera, us);
    const std::pair<const char*, calib::HandEyeMethod> ours[] = {
        {"lapnav_tsai_lenz", calib::HandEyeMethod::tsai_lenz},
        {"lapnav_park_martin", calib::HandEyeMethod::park_martin},
        {"lapnav_daniilidis", calib::HandEyeMethod::daniilidis}};
    for (const auto& [name, m] : ours) {
      t0 = Clock::now();
      auto x = calib::solve_hand_eye(s, m);
      const double t = since_us(t0);
      if (x) add(sums[name], x.value(), world.T_sensor_camera, t);
    }
    t0 = Clock::now();
    const auto cv = calib::opencv_hand_eye(s);
    const double all_five = since_us(t0);
    for (const auto& r : cv) add(sums["opencv_" + r.method], r.T_sensor_camera, world.T_sensor_camera, all_five / 5);
  }
  return sums;
}

// Closures against reprojection error on the same image stations, 12 sets a point.
std::map<std::string, Sum> hand_eye_images_point(double noise_deg) {
  const sim::HandEyeWorld world;
  const core::CameraModel lens = sim::default_sim_camera(720, 576);
  calib::HandEyeNoise noise;
  noise.tracker_deg = noise_deg, noise.tracker_mm = 2 * noise_deg;
  std::map<std::string, Sum> sums;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    const auto scene = sim::simulated_hand_eye_images(world, lens, calib::Pattern{}, 12, 0.2, noise, seed);
    auto t0 = Clock::now();
    auto c = calib::calibrate_hand_eye(scene.poses, {.noise = noise, .bootstrap = 0});
    const double closures_us = since_us(t0);
    if (!c) continue;
    add(sums["lapnav"], c.value().T_sensor_camera, world.T_sensor_camera, closures_us);
    t0 = Clock::now();
    auto r = calib::refine_hand_eye_on_images(
        scene.images, lens, c.value().T_sensor_camera, c.value().T_field_target,
        {.pixel_sd = 0.2, .tracker_mm = noise.tracker_mm, .tracker_deg = noise.tracker_deg});
    if (r) add(sums["lapnav_images"], r.value().T_sensor_camera, world.T_sensor_camera, closures_us + since_us(t0));
    t0 = Clock::now();
    const auto cv = calib::opencv_hand_eye(scene.poses);
    const double all_five = since_us(t0);
    for (const auto& o : cv)
      if (o.method == "Tsai") add(sums["opencv_Tsai"], o.T_sensor_camera, world.T_sensor_camera, all_five / 5);
  }
  return sums;
}

}  // namespace

int main() {
  std::filesystem::create_directories("build/reports");
  std::FILE* he = std::fopen("build/reports/handeye_error.csv", "w");
  std::FILE* cam = std::fopen("build/reports/camera_calibration_error.csv", "w");
  if (!he || !cam) return 1;
  std::fprintf(he,
               "sweep,tracker_noise_deg,span_deg,method,rotation_error_deg,translation_error_mm,us_per_solve,time_vs_"
               "opencv_tsai\n");
  const auto write = [&](const char* sweep, double noise, double span, const std::map<std::string, Sum>& sums) {
    const double base = sums.at("opencv_Tsai").us / sums.at("opencv_Tsai").n;
    for (const auto& [name, s] : sums)
      std::fprintf(he, "%s,%.3f,%.0f,%s,%.4f,%.4f,%.1f,%.2f\n", sweep, noise, span, name.c_str(), s.deg / s.n,
                   s.mm / s.n, s.us / s.n, (s.us / s.n) / base);
    const Sum& ours = sums.at("lapnav");
    std::printf("hand-eye %-6s noise %.2f deg span %2.0f deg: lapnav %.3f deg %.2f mm %.0f us", sweep, noise, span,
                ours.deg / ours.n, ours.mm / ours.n, ours.us / ours.n);
    const Sum& tsai = sums.at("opencv_Tsai");
    std::printf(" | OpenCV Tsai %.3f deg %.2f mm %.0f us", tsai.deg / tsai.n, tsai.mm / tsai.n, base);
    if (sums.count("lapnav_images")) {
      const Sum& im = sums.at("lapnav_images");
      std::printf(" | on images %.3f deg %.2f mm %.0f us", im.deg / im.n, im.mm / im.n, im.us / im.n);
    }
    std::printf("\n");
  };
  for (double noise : {0.05, 0.1, 0.2, 0.4}) write("noise", noise, 35, hand_eye_point(noise, 35));
  for (double span : {8.0, 15.0, 25.0, 45.0}) write("span", 0.15, span, hand_eye_point(0.15, span));
  for (double noise : {0.02, 0.05, 0.15}) write("pixels", noise, 35, hand_eye_images_point(noise));

  std::fprintf(cam, "model,views,noise_px,fx_error_percent,principal_point_error_px,rms_px,ms_per_calibration\n");
  for (const auto& [model, truth] : {std::pair{calib::LensModel::standard, sim::default_sim_camera(720, 576)},
                                     std::pair{calib::LensModel::fisheye, sim::default_sim_fisheye(720, 576)}})
    for (int views : {4, 6, 8, 12, 20})
      for (double noise : {0.05, 0.1, 0.3, 0.5}) {
        double fx = 0, pp = 0, rms = 0, ms = 0;
        int n = 0;
        const bool fisheye = model == calib::LensModel::fisheye;
        for (unsigned seed = 1; seed <= 10; ++seed) {
          const auto v = fisheye ? sim::simulated_target_views(truth, calib::Pattern{}, views, noise, seed, 50, 2.4)
                                 : sim::simulated_target_views(truth, calib::Pattern{}, views, noise, seed);
          const auto t0 = Clock::now();
          auto c = calib::calibrate_camera(v, 720, 576, {.model = model});
          const double t = since_us(t0) / 1000;
          if (!c) continue;
          fx += 100 * std::abs(c.value().camera.fx - truth.fx) / truth.fx;
          pp += std::hypot(c.value().camera.cx - truth.cx, c.value().camera.cy - truth.cy);
          rms += c.value().rms_px, ms += t, ++n;
        }
        if (n == 0) continue;
        const char* name = fisheye ? "fisheye" : "standard";
        std::fprintf(cam, "%s,%d,%.2f,%.4f,%.4f,%.4f,%.2f\n", name, views, noise, fx / n, pp / n, rms / n, ms / n);
        std::printf(
            "camera %-8s %2d views noise %.2f px: fx %.3f %%, principal point %.2f px, %.1f ms (%d of 10 sets)\n", name,
            views, noise, fx / n, pp / n, ms / n, n);
      }
  // The renderer's grid of quads (thesis sec. 4.3.2): its error against the exact map for the
  // PAL lens and a 1080p one, against the vertices drawn per frame (the cost knob).
  std::FILE* grid = std::fopen("build/reports/undistortion_grid_error.csv", "w");
  if (!grid) return 1;
  std::fprintf(grid, "camera,n,vertices,max_error_px,rms_error_px\n");
  for (const auto& [name, lens] :
       {std::pair{"PAL", sim::default_sim_camera(720, 576)}, std::pair{"1080p", sim::default_sim_camera(1920, 1080)}})
    for (int n = 4; n <= 128; n *= 2) {
      const core::GridError e = core::grid_error(lens, core::pinhole_of(lens), n);
      std::fprintf(grid, "%s,%d,%d,%.5f,%.5f\n", name, n, (n + 1) * (n + 1), e.max_px, e.rms_px);
      std::printf("undistortion grid %s N = %3d: max %.4f px, RMS %.4f px\n", name, n, e.max_px, e.rms_px);
    }
  std::fclose(grid);
  std::fclose(he);
  std::fclose(cam);
  return 0;
}
