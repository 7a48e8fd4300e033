#pragma once
// Ground-truth tool motion for the tracker emulators: a seeded, smooth trajectory per tool
// (sums of slow sinusoids in position and rotation vector) plus Gaussian measurement jitter
// that is a pure function of (seed, tool, sample index), so a test can ask for exactly the
// pose the emulator put on the wire.
#include <Eigen/Geometry>
#include <cstdint>

namespace lapnav::sim {

struct Pose {
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
};

struct JitterModel {
  double position_sigma_mm = 0.2;  // Aurora 6DOF static RMS is of this order
  double rotation_sigma_rad = 0.001;
};

class Trajectory {
 public:
  Trajectory(std::uint64_t seed, int tools, JitterModel jitter = {});
  Pose truth(int tool, double t_s) const;
  // The pose of measurement `index` taken at time t_s: truth plus that sample's jitter.
  Pose measured(int tool, std::uint64_t index, double t_s) const { return jittered(tool, index, truth(tool, t_s)); }
  // Any true pose plus measurement `index`'s jitter (a world's motion instead of this one's).
  Pose jittered(int tool, std::uint64_t index, Pose truth) const;
  int tools() const { return tools_; }

 private:
  struct Wave {
    Eigen::Vector3d amplitude, frequency_hz, phase;
  };
  std::uint64_t seed_;
  int tools_;
  JitterModel jitter_;
  Eigen::Vector3d centre_[16];
  Wave position_[16], rotation_[16];
};

// Counter-based normal deviate: the same (seed, a, b, c) always gives the same value.
double gaussian(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t c);
double uniform01(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t c);

}  // namespace lapnav::sim
