#include "lapnav/sim/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace lapnav::sim {
namespace {
std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
}  // namespace

double uniform01(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  const std::uint64_t h = splitmix(splitmix(splitmix(splitmix(seed) ^ a) ^ b) ^ c);
  return (static_cast<double>(h >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

double gaussian(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  const double u1 = uniform01(seed, a, b, 2 * c), u2 = uniform01(seed, a, b, 2 * c + 1);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

Trajectory::Trajectory(std::uint64_t seed, int tools, JitterModel jitter)
    : seed_(seed), tools_(std::clamp(tools, 1, 16)), jitter_(jitter) {
  for (int k = 0; k < tools_; ++k) {
    auto u = [&](int i) { return uniform01(seed, 1000 + k, i, 0); };
    // A tool somewhere in front of the field generator (Aurora planar FG: z away from it).
    centre_[k] = {-100 + 200 * u(0), -100 + 200 * u(1), -250 - 100 * u(2)};
    for (int i = 0; i < 3; ++i) {
      position_[k].amplitude[i] = 10 + 40 * u(10 + i);
      position_[k].frequency_hz[i] = 0.05 + 0.3 * u(20 + i);
      position_[k].phase[i] = 2 * std::numbers::pi * u(30 + i);
      rotation_[k].amplitude[i] = 0.2 + 1.2 * u(40 + i);  // up to ~80 deg about each axis
      rotation_[k].frequency_hz[i] = 0.05 + 0.2 * u(50 + i);
      rotation_[k].phase[i] = 2 * std::numbers::pi * u(60 + i);
    }
  }
}

Pose Trajectory::truth(int tool, double t) const {
  const int k = std::clamp(tool, 0, tools_ - 1);
  Pose p;
  Eigen::Vector3d rv;
  for (int i = 0; i < 3; ++i) {
    p.position_mm[i] =
        centre_[k][i] + position_[k].amplitude[i] *
                            std::sin(2 * std::numbers::pi * position_[k].frequency_hz[i] * t + position_[k].phase[i]);
    rv[i] = rotation_[k].amplitude[i] *
            std::sin(2 * std::numbers::pi * rotation_[k].frequency_hz[i] * t + rotation_[k].phase[i]);
  }
  const double angle = rv.norm();
  p.orientation = angle > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, rv / angle)) : Eigen::Quaterniond::Identity();
  return p;
}

Pose Trajectory::jittered(int tool, std::uint64_t index, Pose p) const {
  const auto k = static_cast<std::uint64_t>(tool);
  Eigen::Vector3d dp, dr;
  for (int i = 0; i < 3; ++i) {
    dp[i] = jitter_.position_sigma_mm * gaussian(seed_, k, index, static_cast<std::uint64_t>(i));
    dr[i] = jitter_.rotation_sigma_rad * gaussian(seed_, k, index, static_cast<std::uint64_t>(3 + i));
  }
  p.position_mm += dp;
  const double a = dr.norm();
  if (a > 0) p.orientation = (p.orientation * Eigen::Quaterniond(Eigen::AngleAxisd(a, dr / a))).normalized();
  if (p.orientation.w() < 0) p.orientation.coeffs() = -p.orientation.coeffs();
  return p;
}

}  // namespace lapnav::sim
