#include "lapnav/core/calib/pivot_calibration.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

namespace lapnav::core::calib {
namespace {

// The least-squares solution over the samples in `use`: x = (p_tip or d, p_pivot).
struct Fit {
  Eigen::Vector3d tip, pivot;
  Eigen::MatrixXd normal_inverse;  // (A^T A)^-1, for the standard deviations
  bool ok = false;
};

Fit solve(const std::vector<Pose>& T, const std::vector<std::size_t>& use, bool five_dof) {
  const int n_tip = five_dof ? 1 : 3;
  Eigen::MatrixXd a(3 * static_cast<Eigen::Index>(use.size()), n_tip + 3);
  Eigen::VectorXd b(a.rows());
  for (std::size_t k = 0; k < use.size(); ++k) {
    const Eigen::Matrix3d r = T[use[k]].rotation.toRotationMatrix();
    const auto row = static_cast<Eigen::Index>(3 * k);
    if (five_dof)
      a.block(row, 0, 3, 1) = r.col(2);
    else
      a.block(row, 0, 3, 3) = r;
    a.block(row, n_tip, 3, 3) = -Eigen::Matrix3d::Identity();
    b.segment<3>(row) = -T[use[k]].translation_mm;
  }
  Fit f;
  const Eigen::MatrixXd ata = a.transpose() * a;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(ata);
  const auto& s = svd.singularValues();
  if (!(s(s.size() - 1) > 1e-9 * s(0))) return f;  // these samples do not determine it
  const Eigen::VectorXd x = ata.ldlt().solve(a.transpose() * b);
  f.tip = five_dof ? Eigen::Vector3d(0, 0, x(0)) : Eigen::Vector3d(x.head<3>());
  f.pivot = x.tail<3>();
  f.normal_inverse = ata.inverse();
  f.ok = x.allFinite();
  return f;
}

double residual_mm(const Pose& T, const Fit& f) { return (T.apply(f.tip) - f.pivot).norm(); }

// How far the samples' rotations spread in their least-spread direction: with R the mean of
// the rotation matrices, a tip offset v moves by (R_i - R) v from sample to sample, so the
// smallest eigenvalue of mean((R_i - R)^T (R_i - R)) is the squared RMS angle (small angles)
// that determines the worst-determined direction of the tip. Roll about the pointer's own axis
// adds nothing along that axis, and this measure does not count it there.
double spread_deg(const std::vector<Pose>& T) {
  Eigen::Matrix3d mean = Eigen::Matrix3d::Zero();
  for (const auto& t : T) mean += t.rotation.toRotationMatrix();
  mean /= static_cast<double>(T.size());
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  for (const auto& t : T) {
    const Eigen::Matrix3d d = t.rotation.toRotationMatrix() - mean;
    m += d.transpose() * d;
  }
  const double least =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(m / static_cast<double>(T.size())).eigenvalues()(0);
  return std::sqrt(std::max(0.0, least)) * 180 / std::numbers::pi;
}

}  // namespace

Result<PivotCalibration> calibrate_pivot(const std::vector<Pose>& T, const PivotOptions& o) {
  if (T.size() < 4)
    return Error{ErrorKind::ill_conditioned,
                 "pivot calibration needs at least 4 samples, got " + std::to_string(T.size())};
  for (std::size_t i = 0; i < T.size(); ++i)
    if (!T[i].is_finite() || std::abs(T[i].rotation.norm() - 1) > 1e-6)
      return invalid("sample " + std::to_string(i) + " is not a finite rigid pose");
  PivotCalibration c;
  c.spread_deg = spread_deg(T);
  if (c.spread_deg < o.min_spread_deg) {
    char s[200];
    std::snprintf(s, sizeof s,
                  "the pointer's swing spreads only %.1f deg RMS (at least %.1f needed): swing it wider about its tip",
                  c.spread_deg, o.min_spread_deg);
    return Error{ErrorKind::ill_conditioned, s};
  }
  // RANSAC on triples; ties go to the smaller residual.
  std::mt19937 rng(o.seed);
  std::uniform_int_distribution<std::size_t> pick(0, T.size() - 1);
  std::vector<std::size_t> best_set;
  double best_rms = INFINITY;
  for (int it = 0; it < o.ransac_iterations; ++it) {
    const std::size_t i = pick(rng), j = pick(rng), k = pick(rng);
    if (i == j || j == k || i == k) continue;
    const Fit f = solve(T, {i, j, k}, o.five_dof);
    if (!f.ok) continue;
    std::vector<std::size_t> set;
    double sum2 = 0;
    for (std::size_t s = 0; s < T.size(); ++s)
      if (const double r = residual_mm(T[s], f); r <= o.inlier_mm) set.push_back(s), sum2 += r * r;
    const double rms = set.empty() ? INFINITY : std::sqrt(sum2 / static_cast<double>(set.size()));
    if (set.size() > best_set.size() || (set.size() == best_set.size() && rms < best_rms))
      best_set = set, best_rms = rms;
  }
  if (best_set.size() * 2 < T.size() || best_set.size() < 4)
    return Error{ErrorKind::ill_conditioned, "fewer than half the samples agree on one pivot point within " +
                                                 std::to_string(o.inlier_mm) + " mm: did the tip slip?"};
  Fit f = solve(T, best_set, o.five_dof);
  if (!f.ok) return Error{ErrorKind::ill_conditioned, "the samples do not determine the tip"};
  // Refit once on the samples the least-squares solution itself accepts.
  std::vector<std::size_t> final_set;
  for (std::size_t s = 0; s < T.size(); ++s)
    if (residual_mm(T[s], f) <= o.inlier_mm) final_set.push_back(s);
  if (final_set.size() >= best_set.size()) {
    if (const Fit g = solve(T, final_set, o.five_dof); g.ok) f = g, best_set = final_set;
  }
  c.tip_mm = f.tip;
  c.pivot_mm = f.pivot;
  c.inlier.assign(T.size(), false);
  double sum2 = 0;
  for (std::size_t s : best_set) {
    c.inlier[s] = true;
    sum2 += std::pow(residual_mm(T[s], f), 2);
  }
  c.inliers = best_set.size();
  c.outliers = T.size() - c.inliers;
  c.rms_mm = std::sqrt(sum2 / static_cast<double>(c.inliers));
  // sd from the residual variance per equation (3 per sample, less the unknowns).
  const double dof = 3.0 * static_cast<double>(c.inliers) - static_cast<double>(f.normal_inverse.rows());
  const double sigma2 = dof > 0 ? sum2 / dof : INFINITY;
  if (o.five_dof)
    c.tip_sd_mm = Eigen::Vector3d(0, 0, std::sqrt(sigma2 * f.normal_inverse(0, 0)));
  else
    c.tip_sd_mm = (sigma2 * f.normal_inverse.diagonal().head<3>()).cwiseSqrt();
  return c;
}

}  // namespace lapnav::core::calib
