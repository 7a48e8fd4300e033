#pragma once
// Fixed-lag smoothing of the pose filter's states (Rauch, Tung and Striebel 1965): a video
// frame is drawn with the pose at its capture time, some 40 to 70 ms back, and by then the
// tracker samples after that time have arrived. The filtered state at t has seen only the
// samples up to t, so it lags the tool by the filter's smoothing; the smoothed state sees the
// later ones too. The backward step from the smoothed state at k+1 to the state at k:
//   C_k = P_k F_k+1^T (P_k+1|k)^-1
//   x_k|m = x_k + C_k (x_k+1|m - x_k+1|k)
// with x_k, P_k filtered at k and x_k+1|k, P_k+1|k the prediction the filter made for k+1 (its
// prior, process noise and manoeuvre scale included). Position per axis, as the filter is (the
// N x N covariance shared by the three axes). Orientation in the filter's error state: the
// difference x_k+1|m - x_k+1|k is [Log(q_prior^-1 q_smoothed), w_smoothed - w_prior] in the
// tangent space at the prior, and the correction is injected q <- q Exp(dtheta), w <- w + dw.
// F is the filter's own: [1 dt; 0 1] (CA: with dt^2/2), and [Exp(-w dt) I dt; 0 I] on the
// orientation. 5-DOF: roll is not a state; its differences are dropped and the result reduced
// to the swing about the coil axis, as the filter does.
// Only the means are smoothed: the covariances reported stay the filtered ones (larger).
#include <cstdint>
#include <optional>

#include "lapnav/core/filter/filtered_pose.hpp"

namespace lapnav::core {

// What the smoother needs of one filter step, beside its FilteredPose.
struct FilterStep {
  std::uint32_t track = 0;  // the track it belongs to; 0: none (a mark, or not from the filter)
  std::uint32_t index = 0;  // propagations since the track's start
  std::int64_t t_ns = 0;
  int position_states = 0;  // 2: CV, 3: CA; 0: no position
  bool has_orientation = false;
  bool five_dof = false;
  // Position: columns p, v, a per axis (row); the per-axis covariance (top-left N used).
  Eigen::Matrix3d x = Eigen::Matrix3d::Zero(), P = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d x_prior = Eigen::Matrix3d::Zero(), P_prior = Eigen::Matrix3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity(), q_prior = Eigen::Quaterniond::Identity();
  Eigen::Vector3d w = Eigen::Vector3d::Zero(), w_prior = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 6, 6> Pr = Eigen::Matrix<double, 6, 6>::Zero(), Pr_prior = Eigen::Matrix<double, 6, 6>::Zero();
};

// True when `later` is the filter's very next step after `earlier` on the same track: its prior
// was predicted from `earlier`'s state. A restart, a candidate or a refuted candidate's return
// to the established track breaks the chain, and nothing is smoothed across it.
bool follows(const FilterStep& earlier, const FilterStep& later);

struct SmoothedState {
  Eigen::Matrix3d x = Eigen::Matrix3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
};

SmoothedState filtered_state(const FilterStep& s);

// The backward step: the state at `k` given the smoothed state at `next`, which follows(k, next).
// Empty when a solve is not finite (the filtered state at k is then the best there is).
std::optional<SmoothedState> smooth_back(const FilterStep& k, const FilterStep& next,
                                         const SmoothedState& next_smoothed);

// `pose` (the FilteredPose of the same step) with the smoothed position, velocity, rotation and
// angular velocity.
void apply(const SmoothedState& s, const FilterStep& step, FilteredPose& pose);

}  // namespace lapnav::core
