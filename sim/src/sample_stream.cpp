#include "lapnav/sim/sample_stream.hpp"

#include <cmath>
#include <numbers>

#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::sim {
namespace {
constexpr double kDeg = std::numbers::pi / 180;
constexpr std::uint64_t kStream = 0x5354;  // keeps these draws apart from the emulators'

Eigen::Vector3d unit_vector(std::uint64_t seed, std::uint64_t index, std::uint64_t salt) {
  Eigen::Vector3d v(gaussian(seed, kStream, index, salt), gaussian(seed, kStream, index, salt + 1),
                    gaussian(seed, kStream, index, salt + 2));
  return v.normalized();
}
}  // namespace

SampleStream::SampleStream(const SampleStreamConfig& config)
    : config_(config), trajectory_(config.seed, 1, JitterModel{0.0, 0.0}) {}

std::int64_t SampleStream::t_ns(std::uint64_t index) const {
  return config_.t0_ns + std::llround(static_cast<double>(index) * 1e9 / config_.rate_hz);
}

core::Pose SampleStream::truth_at(std::int64_t t) const {
  const Pose p = trajectory_.truth(0, config_.motion_speed * static_cast<double>(t - config_.t0_ns) * 1e-9);
  core::Pose out{p.orientation, p.position_mm + config_.offset_mm};
  if (config_.five_dof) out.rotation = core::swing_about(out.rotation, Eigen::Vector3d::UnitZ());
  return out;
}

StreamSample SampleStream::at(std::uint64_t i) const {
  StreamSample out;
  const std::int64_t t = t_ns(i);
  out.truth = truth_at(t);
  const double factor = t >= config_.noisier_from_ns ? config_.noise_factor : 1.0;
  const double sp = factor * config_.position_rms_mm / std::sqrt(3.0),
               sr = factor * config_.rotation_rms_deg * kDeg / std::sqrt(3.0);
  Eigen::Vector3d dp, dr;
  for (int k = 0; k < 3; ++k) {
    dp[k] = sp * gaussian(config_.seed, kStream, i, static_cast<std::uint64_t>(k));
    dr[k] = sr * gaussian(config_.seed, kStream, i, static_cast<std::uint64_t>(3 + k));
  }
  out.jump = config_.jump_probability > 0 && uniform01(config_.seed, kStream, i, 99) < config_.jump_probability;
  if (out.jump) {
    dp += config_.jump_mm * unit_vector(config_.seed, i, 10);
    dr += config_.jump_deg * kDeg * unit_vector(config_.seed, i, 20);
  }
  core::ToolSample& s = out.sample;
  s.t_sample_ns = s.t_receive_ns = t;
  s.device_frame = static_cast<std::uint32_t>(i);
  s.set_tool_name("0A");
  s.status = core::ToolStatus::ok;
  s.has_position = s.has_orientation = true;
  s.position_mm = out.truth.translation_mm + dp;
  Eigen::Quaterniond q = (out.truth.rotation * core::so3_exp(dr)).normalized();
  if (config_.five_dof) q = core::swing_about(q, Eigen::Vector3d::UnitZ());
  s.orientation = core::canonical(q);
  s.quality = 0.1;
  return out;
}

}  // namespace lapnav::sim
