#pragma once
// The pose filter run over the simulator's Aurora-like stream against its truth
// (sim/sample_stream.hpp), for the filter's tests: the RMS errors of the raw samples and of the
// filter's states, its counters and mean NIS, and the checks every state must pass.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>

#include "lapnav/core/filter/pose_filter.hpp"
#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/sim/sample_stream.hpp"

namespace lapnav::core::testing_streams {

// A hand-held laparoscope: peaks of ~45 mm/s and ~0.9 rad/s (sim::SampleStreamConfig).
constexpr double kLaparoscope = 0.4;

struct Rms {
  double sum_p = 0, sum_r = 0;
  int n = 0;
  void add(const Pose& a, const Pose& b) {
    sum_p += (a.translation_mm - b.translation_mm).squaredNorm();
    sum_r += std::pow(angle_between(a.rotation, b.rotation), 2);
    ++n;
  }
  double position() const { return std::sqrt(sum_p / n); }
  double rotation() const { return std::sqrt(sum_r / n); }
};

// The checks every state must pass, whatever went in.
inline void expect_sound(const PoseFilter& f) {
  const FilteredPose s = f.state();
  ASSERT_TRUE(s.T_field_sensor.is_finite());
  ASSERT_TRUE(s.velocity_mm_s.allFinite());
  ASSERT_TRUE(s.angular_velocity_rad_s.allFinite());
  ASSERT_NEAR(s.T_field_sensor.rotation.norm(), 1.0, 1e-12);
  const int n = f.config().model == MotionModel::constant_velocity ? 2 : 3;
  const Eigen::MatrixXd pp = f.position_covariance().topLeftCorner(n, n);
  const Eigen::Matrix<double, 6, 6> pr = f.rotation_covariance();
  ASSERT_TRUE(pp.allFinite() && pr.allFinite());
  ASSERT_LT((pp - pp.transpose()).cwiseAbs().maxCoeff(), 1e-12 * pp.cwiseAbs().maxCoeff());
  ASSERT_LT((pr - pr.transpose()).cwiseAbs().maxCoeff(), 1e-12 * pr.cwiseAbs().maxCoeff());
  ASSERT_EQ(Eigen::LLT<Eigen::MatrixXd>(pp).info(), Eigen::Success) << pp;
  using Llt6 = Eigen::LLT<Eigen::Matrix<double, 6, 6>>;
  ASSERT_EQ(Llt6(pr).info(), Eigen::Success) << pr;
}

struct StreamRun {
  Rms raw, filtered;
  PoseFilterCounters counters;
  double mean_nis_position = 0, mean_nis_rotation = 0;
};

inline StreamRun run_stream(const sim::SampleStreamConfig& sc, const PoseFilterConfig& fc, int n, int skip = 40) {
  const sim::SampleStream stream(sc);
  PoseFilter f(fc);
  StreamRun r;
  int nis_n = 0;
  for (int i = 0; i < n; ++i) {
    const auto s = stream.at(static_cast<std::uint64_t>(i));
    const UpdateOutcome o = f.update(s.sample);
    if (o == UpdateOutcome::accepted) {
      r.mean_nis_position += f.last_innovation().position_nis;
      r.mean_nis_rotation += f.last_innovation().rotation_nis;
      ++nis_n;
    }
    if (i < skip || s.jump) continue;  // let the filter converge; spikes are not "raw error"
    r.raw.add({s.sample.orientation, s.sample.position_mm}, s.truth);
    r.filtered.add(f.state().T_field_sensor, s.truth);
  }
  r.counters = f.counters();
  r.mean_nis_position /= nis_n;
  r.mean_nis_rotation /= nis_n;
  expect_sound(f);
  return r;
}

}  // namespace lapnav::core::testing_streams
