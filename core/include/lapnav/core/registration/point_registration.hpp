#pragma once
// Fiducial registration of the CT to the tracker's field (thesis sec. 4.5.1, eq.
// 4.15): the rigid transform T_field_ct minimising sum |T p_ct_i - p_field_i|^2 over paired
// fiducials, by Eigen::umeyama without scaling (Umeyama's SVD with the sign correction, so the
// result is always a rotation: where the thesis' R = U V^T would have det -1 it takes the
// nearest proper rotation instead of a reflection).
// With the figures that say how far to trust it (Fitzpatrick, West and Maurer, IEEE TMI 17(5)
// 1998, for isotropic fiducial localisation error FLE):
//   <FRE^2> = (1 - 2/N) <FLE^2>, so FLE is estimated as FRE sqrt(N / (N - 2)) unless given;
//   <TRE^2(r)> = <FLE^2>/N (1 + 1/3 sum_k d_k^2 / f_k^2), d_k the target's distance from the
//   fiducials' k-th principal axis and f_k the fiducials' RMS distance from it;
// each fiducial's residual, the leave-one-out error (the fiducial's distance from where the
// others' registration puts it: a real TRE sample), and warnings for poor configurations.
#include <optional>
#include <string>
#include <vector>

#include "lapnav/core/geometry/pose.hpp"

namespace lapnav::core::registration {

// The rigid transform taking `from` onto `to` (pairs by index) in the least-squares sense.
// Refused with the reason for fewer than 3 pairs, non-finite points, or points that lie on a
// line (the rotation about it is not determined).
Result<Pose> rigid_fit(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to);

// Fitzpatrick's predicted RMS TRE at `target` (same frame as `fiducials`) for an RMS FLE.
double predicted_tre_mm(const std::vector<Eigen::Vector3d>& fiducials, const Eigen::Vector3d& target,
                        double fle_rms_mm);

struct Fiducial {
  std::string name;
  Eigen::Vector3d position_mm;
};

struct RegistrationOptions {
  std::optional<double> fle_rms_mm;  // the fiducial localisation error, when known
  std::size_t recommended_fiducials = 4;
  double collinear_ratio = 0.01;  // refused: the configuration's second extent / its first
  double thin_ratio = 0.1;        // warned: second or third extent / first (nearly collinear, nearly coplanar)
  double outside_factor = 1.5;    // warned: a target farther from the fiducials' centroid than this times theirs
  double outlier_factor = 3;      // warned: a leave-one-out error this many times the median (and over 1 mm)
};

struct TargetPrediction {
  std::string name;
  Eigen::Vector3d ct_mm, field_mm;  // where it is, and where the registration puts it
  double predicted_tre_mm = 0;
  bool outside = false;  // beyond the fiducials' span
};

struct PointRegistration {
  Pose T_field_ct;
  std::vector<std::string> names;  // the fiducials used, paired
  double fre_rms_mm = 0;
  std::vector<double> residual_mm;       // per fiducial
  std::vector<double> leave_one_out_mm;  // per fiducial (needs 4 or more)
  double fle_rms_mm = 0;                 // given, or estimated from FRE
  bool fle_estimated = true;
  std::vector<TargetPrediction> targets;
  std::vector<std::string> warnings;
};

// Fiducials pair by name when every one has a (unique) name, else by order. Names in only one
// list are left out with a warning; fewer than 3 pairs are refused.
Result<PointRegistration> register_fiducials(const std::vector<Fiducial>& ct, const std::vector<Fiducial>& field,
                                             const std::vector<Fiducial>& targets = {},
                                             const RegistrationOptions& options = {});

}  // namespace lapnav::core::registration
