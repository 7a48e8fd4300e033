#include "lapnav/sim/world.hpp"

#include <cmath>
#include <numbers>

#include "lapnav/sim/trajectory.hpp"

namespace lapnav::sim {
namespace {
constexpr double kTwoPi = 2 * std::numbers::pi;

// Points where two or more capsules of one vessel tree meet, in the phantom's order.
std::vector<WorldTarget> bifurcations(const LiverPhantom& p) {
  std::vector<WorldTarget> out;
  for (std::size_t i = 0; i < p.vessels.size(); ++i) {
    for (const Eigen::Vector3d& end : {p.vessels[i].a_mm, p.vessels[i].b_mm}) {
      bool shared = false, seen = false;
      for (std::size_t j = 0; j < p.vessels.size(); ++j) {
        if (j == i || p.vessels[j].label != p.vessels[i].label) continue;
        const bool meets = (p.vessels[j].a_mm - end).norm() < 1e-9 || (p.vessels[j].b_mm - end).norm() < 1e-9;
        shared |= meets;
        seen |= meets && j < i;  // counted with the earlier capsule
      }
      if (!shared || seen) continue;
      const auto* label = p.table.find(p.vessels[i].label);
      out.push_back({(label ? label->name : "vessel") + " bifurcation " + std::to_string(out.size() + 1), end});
    }
  }
  return out;
}

}  // namespace

World::World(const LiverPhantom& phantom, const WorldConfig& config, std::int64_t t0_ns)
    : phantom_(phantom), config_(config), t0_ns_(t0_ns) {
  trocar_ct_ = phantom.liver_centre_mm + config.scope.trocar_ct_mm;
  aim_ct_ = phantom.liver_centre_mm + config.scope.aim_ct_mm;
  for (int i = 0; i < 5; ++i) {
    frequency_hz_[i] = 0.05 + 0.15 * uniform01(config.seed, 7000, static_cast<std::uint64_t>(i), 0);
    phase_[i] = kTwoPi * uniform01(config.seed, 7001, static_cast<std::uint64_t>(i), 0);
  }
  targets_.push_back({"tumour centre", phantom.tumour_centre_mm});
  for (auto& b : bifurcations(phantom)) targets_.push_back(std::move(b));
}

core::Pose World::T_field_ct(std::int64_t t_ns) const {
  if (config_.breathing_amplitude_mm == 0) return config_.T_field_ct;
  const double b =
      config_.breathing_amplitude_mm * (1 - std::cos(kTwoPi * seconds(t_ns) / config_.breathing_period_s)) / 2;
  return config_.T_field_ct * core::Pose{Eigen::Quaterniond::Identity(), {0, 0, b}};
}

core::Pose World::T_field_camera(std::int64_t t_ns) const {
  const double s = seconds(t_ns);
  auto wave = [&](int i) { return std::sin(kTwoPi * frequency_hz_[i] * s + phase_[i]); };
  const LaparoscopePath& path = config_.scope;
  const Eigen::Vector3d aim =
      aim_ct_ + Eigen::Vector3d(path.aim_amplitude_mm.x() * wave(0), 0, path.aim_amplitude_mm.y() * wave(1));
  const Eigen::Vector3d z = (aim - trocar_ct_).normalized();
  const Eigen::Vector3d centre = trocar_ct_ + (path.depth_mm + path.depth_amplitude_mm * wave(2)) * z;
  // Image down is the patient's inferior (-z in LPS), then rolled about the shaft.
  const Eigen::Vector3d y = (-Eigen::Vector3d::UnitZ() + z.z() * z).normalized();
  Eigen::Matrix3d R;
  R.col(0) = y.cross(z);
  R.col(1) = y;
  R.col(2) = z;
  const double roll = path.roll_amplitude_deg * std::numbers::pi / 180 * wave(3);
  const core::Pose T_ct_camera{Eigen::Quaterniond(R * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ())).normalized(),
                               centre};
  // The scope is fixed to the patient's frame at rest; breathing moves the liver, not the scope.
  return config_.T_field_ct * T_ct_camera;
}

core::Pose World::T_field_sensor(std::int64_t t_ns) const {
  return T_field_camera(t_ns) * config_.T_sensor_camera.inverse();
}

core::Pose World::T_camera_ct(std::int64_t t_ns) const { return T_field_camera(t_ns).inverse() * T_field_ct(t_ns); }

core::Pose World::T_field_instrument(std::int64_t t_ns) const {
  // Through a trocar to the patient's left of the scope's, the tip circling 10 mm about a point
  // 20 mm in front of the liver's centre; the instrument's z axis runs from the tip up the shaft.
  const double s = seconds(t_ns);
  const Eigen::Vector3d trocar = phantom_.liver_centre_mm + Eigen::Vector3d(90, -200, -40);
  const Eigen::Vector3d tip =
      phantom_.liver_centre_mm + Eigen::Vector3d(10 * std::cos(kTwoPi * 0.1 * s), -70, 10 * std::sin(kTwoPi * 0.1 * s));
  const Eigen::Vector3d up = (trocar - tip).normalized();
  const core::Pose T_ct_instrument{Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), up), tip};
  return config_.T_field_ct * T_ct_instrument;
}

}  // namespace lapnav::sim
