#pragma once
// An Aurora-like stream of tool samples with known truth, for filter and time tests without a
// serial link: the seeded smooth Trajectory, sampled at a fixed rate, plus Gaussian jitter of
// a given 3D RMS and, optionally, single-sample distortion spikes (metal near the field: a
// jump of jump_mm in a random direction and jump_deg about a random axis). Each sample is a
// pure function of (seed, index).
#include <cstdint>

#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/core/tool_sample.hpp"
#include "lapnav/sim/trajectory.hpp"

namespace lapnav::sim {

struct SampleStreamConfig {
  std::uint64_t seed = 1;
  // Time runs this much faster along the trajectory: 1 is the emulators' motion (peaks of
  // ~110 mm/s and ~2 rad/s); 0.3 is a hand-held laparoscope (~35 mm/s, ~0.7 rad/s).
  double motion_speed = 1.0;
  double rate_hz = 40.0;
  double position_rms_mm = 0.5;  // 3D RMS, so sigma per axis is this / sqrt(3)
  double rotation_rms_deg = 0.3;
  // The field turns noisier (metal brought near, the tool towards the volume's edge): from this
  // time on the jitter is noise_factor times the above. The quality value stays nominal.
  std::int64_t noisier_from_ns = INT64_MAX;
  double noise_factor = 1.0;
  double jump_probability = 0.0;
  double jump_mm = 5.0;
  double jump_deg = 3.0;
  Eigen::Vector3d offset_mm = Eigen::Vector3d::Zero();  // moves the whole scene
  bool five_dof = false;  // orientation reported as NDI does for one coil: the swing about z
  std::int64_t t0_ns = 1'000'000'000;
};

struct StreamSample {
  core::ToolSample sample;
  core::Pose truth;
  bool jump = false;
};

class SampleStream {
 public:
  explicit SampleStream(const SampleStreamConfig& config);
  StreamSample at(std::uint64_t index) const;
  core::Pose truth_at(std::int64_t t_ns) const;
  std::int64_t t_ns(std::uint64_t index) const;
  const SampleStreamConfig& config() const { return config_; }

 private:
  SampleStreamConfig config_;
  Trajectory trajectory_;
};

}  // namespace lapnav::sim
