#pragma once
// Rotations on Eigen quaternions (Hamilton, w x y z; docs/architecture.md "Frames, units, time").
// Every function here is total: it stays finite at angle 0, at 180 deg and at gimbal lock.
//
//   exp(phi)  = (cos(|phi|/2), sin(|phi|/2) phi/|phi|)        SO(3) exponential, phi in rad
//   log(q)    = 2 atan2(|v|, w) v/|v|, with w >= 0 first        its inverse, |log q| <= pi
//   slerp     = q0 exp(t log(q0^-1 q1)) on the shorter arc
//   average   = the eigenvector of M = sum w_i q_i q_i^T with the largest eigenvalue
//               (Markley et al. 2007, "Averaging quaternions"): the rotation minimising the
//               weighted sum of squared chordal distances; sign-blind by construction.
#include <Eigen/Geometry>
#include <span>

#include "lapnav/core/result.hpp"

namespace lapnav::core {

// w >= 0: the one of q and -q that is printed and stored.
Eigen::Quaterniond canonical(const Eigen::Quaterniond& q);

Eigen::Quaterniond so3_exp(const Eigen::Vector3d& rotation_vector_rad);
Eigen::Vector3d so3_log(const Eigen::Quaterniond& q);
// [v]x, so that skew(a) * b == a.cross(b).
Eigen::Matrix3d skew(const Eigen::Vector3d& v);

// Angle of the rotation q0^-1 q1, in [0, pi].
double angle_between(const Eigen::Quaterniond& q0, const Eigen::Quaterniond& q1);

// Shortest-arc interpolation, t in [0, 1] (t outside extrapolates along the same geodesic).
Eigen::Quaterniond slerp(const Eigen::Quaterniond& q0, const Eigen::Quaterniond& q1, double t);

// Weighted rotation average. Refuses an empty set, non-positive weights, and a set whose
// average is not unique (the two largest eigenvalues of M within 1e-9 of each other, e.g.
// two rotations 180 deg apart with equal weight).
Result<Eigen::Quaterniond> average_rotation(std::span<const Eigen::Quaterniond> rotations,
                                            std::span<const double> weights = {});

// The trackers' Euler convention (Ascension azimuth, elevation, roll; NDI uses the same
// order): R = Rz(azimuth) Ry(elevation) Rx(roll). Built from half angles, so well defined at
// elevation +-90 deg; the inverse sets roll to 0 at gimbal lock and gives azimuth all of
// azimuth -/+ roll, the only part that is defined there.
Eigen::Quaterniond quaternion_from_euler_zyx(double azimuth_rad, double elevation_rad, double roll_rad);
Eigen::Vector3d euler_zyx_from_quaternion(const Eigen::Quaterniond& q);  // (azimuth, elevation, roll)

// The rotation nearest (Frobenius) to a matrix with positive determinant: Newton iteration for
// the orthogonal polar factor, X <- (X + X^-T) / 2 (Higham 1986). For matrices a few percent
// off orthonormal (the MiniBird's own, a 4x4 read from a file).
Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& m);

// Swing-twist split about the body axis a (unit): q = swing * twist, twist a rotation about a,
// swing a rotation about an axis perpendicular to a. A 5-DOF sensor measures only the swing
// about its coil axis (local z); NDI reports exactly the swing (qz == 0).
Eigen::Quaterniond swing_about(const Eigen::Quaterniond& q, const Eigen::Vector3d& axis);

}  // namespace lapnav::core
