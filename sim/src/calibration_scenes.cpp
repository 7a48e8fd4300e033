#include "lapnav/sim/calibration_scenes.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "lapnav/core/calib/target_detection.hpp"
#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::sim {
namespace {
constexpr double kDeg = std::numbers::pi / 180;

core::Pose jitter(const core::Pose& p, double mm, double deg, std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  const Eigen::Vector3d dr(n(rng), n(rng), n(rng)), dt(n(rng), n(rng), n(rng));
  return {(core::so3_exp(deg * kDeg * dr) * p.rotation).normalized(), p.translation_mm + mm * dt};
}
}  // namespace

core::Pose random_target_pose(std::mt19937& rng, const core::calib::Pattern& p, double tilt_max_deg, double spread) {
  std::uniform_real_distribution<double> u(-1, 1);
  const double axis_angle = std::numbers::pi * u(rng), tilt = tilt_max_deg * kDeg * (0.3 + 0.7 * std::abs(u(rng)));
  const Eigen::Vector3d axis(std::cos(axis_angle), std::sin(axis_angle), 0);
  const Eigen::Quaterniond r = Eigen::Quaterniond(Eigen::AngleAxisd(tilt, axis)) *
                               Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * u(rng), Eigen::Vector3d::UnitZ()));
  const auto pts = core::calib::pattern_points_mm(p);
  const Eigen::Vector3d centre = 0.5 * (pts.front() + pts.back());
  const double z = 280 + 60 * u(rng);
  const Eigen::Vector3d at(spread * z * 0.35 * u(rng), spread * z * 0.28 * u(rng), z);
  return {r, at - r * centre};
}

std::vector<core::calib::TargetView> simulated_target_views(const core::CameraModel& cam, const core::calib::Pattern& p,
                                                            int n, double noise_px, unsigned seed, double tilt_max_deg,
                                                            double spread) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, noise_px);
  std::vector<core::calib::TargetView> views;
  while (static_cast<int>(views.size()) < n) {
    const core::Pose T = random_target_pose(rng, p, tilt_max_deg, spread);
    core::calib::TargetView v{"view" + std::to_string(views.size()), {}, core::calib::pattern_points_mm(p)};
    bool inside = true;
    for (const auto& x : v.target_mm) {
      const auto px = cam.project(T.apply(x));
      inside = inside && px && px->x() > 5 && px->y() > 5 && px->x() < cam.width - 6 && px->y() < cam.height - 6;
      if (inside) v.image_px.push_back(*px + Eigen::Vector2d(noise(rng), noise(rng)));
    }
    if (inside) views.push_back(std::move(v));
  }
  return views;
}

std::vector<core::calib::HandEyeStation> simulated_hand_eye_stations(const HandEyeWorld& w, int n,
                                                                     const core::calib::HandEyeNoise& noise,
                                                                     unsigned seed, double tilt_deg,
                                                                     const Eigen::Vector3d* only_axis) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<core::calib::HandEyeStation> out;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d axis = only_axis ? *only_axis : Eigen::Vector3d(u(rng), u(rng), 0.3 * u(rng)).normalized();
    const Eigen::Quaterniond r(Eigen::AngleAxisd(tilt_deg * kDeg * u(rng), axis));
    const core::Pose E{r, Eigen::Vector3d(20 * u(rng), 20 * u(rng), 300 + 50 * u(rng))};  // T_camera_target
    const core::Pose N = w.T_field_target * E.inverse() * w.T_sensor_camera.inverse();    // T_field_sensor
    out.push_back(
        {jitter(N, noise.tracker_mm, noise.tracker_deg, rng), jitter(E, noise.camera_mm, noise.camera_deg, rng)});
  }
  return out;
}

HandEyeImageScene simulated_hand_eye_images(const HandEyeWorld& w, const core::CameraModel& camera,
                                            const core::calib::Pattern& pattern, int n, double pixel_sd,
                                            const core::calib::HandEyeNoise& tracker_noise, unsigned seed,
                                            double tilt_deg) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> noise(0, pixel_sd);
  const auto points = core::calib::pattern_points_mm(pattern);
  const Eigen::Vector3d centre = 0.5 * (points.front() + points.back());
  HandEyeImageScene scene;
  while (static_cast<int>(scene.images.size()) < n) {
    const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), 0.3 * u(rng)).normalized();
    const Eigen::Quaterniond r(Eigen::AngleAxisd(tilt_deg * kDeg * u(rng), axis));
    const core::Pose E{r,
                       Eigen::Vector3d(20 * u(rng), 20 * u(rng), 300 + 50 * u(rng)) - r * centre};  // T_camera_target
    const core::Pose N = w.T_field_target * E.inverse() * w.T_sensor_camera.inverse();
    core::calib::HandEyeImageStation st{
        jitter(N, tracker_noise.tracker_mm, tracker_noise.tracker_deg, rng), {}, points};
    bool inside = true;
    for (const auto& p : points) {
      const auto px = camera.project(E.apply(p));
      inside = inside && px && px->x() > 5 && px->y() > 5 && px->x() < camera.width - 6 && px->y() < camera.height - 6;
      if (inside) st.image_px.push_back(*px + Eigen::Vector2d(noise(rng), noise(rng)));
    }
    if (!inside) continue;
    const auto seen = core::calib::target_pose(camera, st.image_px, points);
    if (!seen) continue;
    scene.poses.push_back({st.T_field_sensor, seen.value().T_camera_target});
    scene.images.push_back(std::move(st));
  }
  return scene;
}

}  // namespace lapnav::sim
