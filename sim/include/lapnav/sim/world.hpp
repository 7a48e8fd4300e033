#pragma once
// The simulated operating room's ground truth (docs/testing.md "The simulator"): the patient's
// CT placed in the tracker's field at a true T_field_ct, moved by breathing; a laparoscope
// pivoting through its trocar and looking over the liver, on a seeded smooth path; the true
// hand-eye transform T_sensor_camera between the scope's EM sensor and its camera; and a second
// tracked instrument. Every pose is a pure function of the time since the world's start, so the
// tracker emulator, the scene camera and the error report all see one world.
//
// Laparoscope (a 0 deg scope, camera looking along the shaft, OpenCV axes: z forward, y down):
//   the shaft goes through the trocar point T toward an aim point A(t) = aim + (a_x sin, 0, a_z
//   sin) that wanders over the liver; the camera sits on it, at depth(t) = depth + d sin past T;
//   it is rolled by roll(t) about the shaft from "image up = patient superior". The aim's
//   frequencies and phases are seeded, between 0.05 and 0.2 Hz (a hand's slow survey).
// Breathing (optional): the liver, and the CT with it, moves along the CT's z (cranio-caudal) by
//   b(t) = amplitude (1 - cos(2 pi t / period)) / 2, so T_field_ct(t) = T_field_ct * shift(b(t)),
//   while the unit's registration is the static T_field_ct: breathing is an error it cannot see.
// The instrument (tool 1) comes in through a second trocar with its tip moving about a point
// near the liver's surface.
#include <cstdint>
#include <string>
#include <vector>

#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/sim/liver_phantom.hpp"

namespace lapnav::sim {

struct LaparoscopePath {
  Eigen::Vector3d trocar_ct_mm{0, 0, 0};  // relative to the liver's centre when the world is made
  Eigen::Vector3d aim_ct_mm{0, 0, 0};     // likewise
  Eigen::Vector2d aim_amplitude_mm{25, 20};
  double depth_mm = 100, depth_amplitude_mm = 15;
  double roll_amplitude_deg = 15;
};

struct WorldConfig {
  std::uint64_t seed = 1;
  core::Pose T_field_ct;
  double breathing_amplitude_mm = 0, breathing_period_s = 4;
  LaparoscopePath scope{{30, -220, -60}, {0, 0, 0}};
  core::Pose T_sensor_camera;  // the true hand-eye transform
  core::CameraModel lens;      // the true intrinsics and distortion
};

// A point of the plan whose overlay error the run reports.
struct WorldTarget {
  std::string name;
  Eigen::Vector3d ct_mm;
};

class World {
 public:
  // The phantom must outlive the world. t0_ns is the host time at which the world's path begins.
  World(const LiverPhantom& phantom, const WorldConfig& config, std::int64_t t0_ns);
  // The path begins at t0_ns instead: a run begins it as its loop starts, so that however long
  // its layers took to set up, the same scene moves the same way in the same seconds of every
  // run. Not while another thread reads the world.
  void begin_at(std::int64_t t0_ns) { t0_ns_ = t0_ns; }

  core::Pose T_field_ct(std::int64_t t_ns) const;  // breathing included
  core::Pose T_field_camera(std::int64_t t_ns) const;
  core::Pose T_field_sensor(std::int64_t t_ns) const;  // what the tracker measures, before noise
  core::Pose T_camera_ct(std::int64_t t_ns) const;     // eq. 4.16 with the truth
  core::Pose T_field_instrument(std::int64_t t_ns) const;
  // The tracked tools in the emulator's order: 0 the laparoscope's sensor, 1 the instrument.
  core::Pose tool(int k, std::int64_t t_ns) const { return k == 0 ? T_field_sensor(t_ns) : T_field_instrument(t_ns); }

  const WorldConfig& config() const { return config_; }
  const LiverPhantom& phantom() const { return phantom_; }
  // The tumour's centre and the vessels' bifurcations (where capsules of one tree meet).
  const std::vector<WorldTarget>& targets() const { return targets_; }

 private:
  double seconds(std::int64_t t_ns) const { return static_cast<double>(t_ns - t0_ns_) * 1e-9; }
  const LiverPhantom& phantom_;
  WorldConfig config_;
  std::int64_t t0_ns_;
  Eigen::Vector3d trocar_ct_, aim_ct_;
  double frequency_hz_[5], phase_[5];
  std::vector<WorldTarget> targets_;
};

}  // namespace lapnav::sim
