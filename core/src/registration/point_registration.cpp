#include "lapnav/core/registration/point_registration.hpp"
#include "lapnav/core/sentence.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

namespace lapnav::core::registration {
namespace {

// The configuration's extents: singular values of the centred points (descending) and the
// principal axes (columns).
struct Extent {
  Eigen::Vector3d sigma;
  Eigen::Matrix3d axes;
  Eigen::Vector3d centroid;
};

Extent extent(const std::vector<Eigen::Vector3d>& p) {
  Extent e{Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero()};
  for (const auto& x : p) e.centroid += x;
  e.centroid /= static_cast<double>(p.size());
  Eigen::MatrixXd c(3, static_cast<Eigen::Index>(p.size()));
  for (std::size_t i = 0; i < p.size(); ++i) c.col(static_cast<Eigen::Index>(i)) = p[i] - e.centroid;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(c, Eigen::ComputeFullU);
  e.sigma = svd.singularValues().head<3>();
  if (svd.singularValues().size() < 3) e.sigma = Eigen::Vector3d::Zero();
  e.axes = svd.matrixU();
  return e;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

Result<Pose> rigid_fit(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to) {
  if (from.size() != to.size()) return invalid("the two point lists differ in length");
  if (from.size() < 3)
    return Error{ErrorKind::ill_conditioned,
                 "a rigid registration needs 3 or more paired points, got " + std::to_string(from.size())};
  for (std::size_t i = 0; i < from.size(); ++i)
    if (!from[i].allFinite() || !to[i].allFinite()) return invalid("point " + std::to_string(i + 1) + " is not finite");
  for (const auto* side : {&from, &to}) {
    const Extent e = extent(*side);
    // Coordinates far from the origin (a CT's LPS millimetres) are centred first, so the
    // ratio is not lost to their magnitude.
    if (!(e.sigma(1) > 1e-9 * std::max(1.0, e.sigma(0))))
      return Error{ErrorKind::ill_conditioned, "the points lie on one line: the rotation about it is not determined"};
  }
  Eigen::Matrix3Xd a(3, static_cast<Eigen::Index>(from.size())), b(3, static_cast<Eigen::Index>(to.size()));
  for (std::size_t i = 0; i < from.size(); ++i)
    a.col(static_cast<Eigen::Index>(i)) = from[i], b.col(static_cast<Eigen::Index>(i)) = to[i];
  const Eigen::Matrix4d m = Eigen::umeyama(a, b, false);
  auto pose = pose_from_matrix(m, 1e-6);
  if (!pose || !pose.value().is_finite())
    return Error{ErrorKind::ill_conditioned, "the registration is not a finite rotation and translation"};
  return pose;
}

double predicted_tre_mm(const std::vector<Eigen::Vector3d>& fiducials, const Eigen::Vector3d& target,
                        double fle_rms_mm) {
  const Extent e = extent(fiducials);
  const double n = static_cast<double>(fiducials.size());
  double sum = 0;
  for (int k = 0; k < 3; ++k) {
    // f_k^2: the mean squared distance of the fiducials from axis k = the variance across the
    // other two axes.
    const double f2 = (e.sigma.squaredNorm() - e.sigma(k) * e.sigma(k)) / n;
    const Eigen::Vector3d r = target - e.centroid;
    const double along = r.dot(e.axes.col(k));
    const double d2 = r.squaredNorm() - along * along;
    sum += d2 / f2;
  }
  return std::sqrt(fle_rms_mm * fle_rms_mm / n * (1 + sum / 3));
}

Result<PointRegistration> register_fiducials(const std::vector<Fiducial>& ct, const std::vector<Fiducial>& field,
                                             const std::vector<Fiducial>& targets, const RegistrationOptions& o) {
  PointRegistration r;
  std::vector<Eigen::Vector3d> from, to;
  const auto named = [](const std::vector<Fiducial>& v) {
    std::set<std::string> names;
    for (const auto& f : v)
      if (f.name.empty() || !names.insert(f.name).second) return false;
    return true;
  };
  if (named(ct) && named(field)) {
    std::map<std::string, Eigen::Vector3d> in_field;
    for (const auto& f : field) in_field[f.name] = f.position_mm;
    for (const auto& f : ct) {
      const auto it = in_field.find(f.name);
      if (it == in_field.end()) {
        r.warnings.push_back(f.name + " is in the CT only: left out");
        continue;
      }
      r.names.push_back(f.name), from.push_back(f.position_mm), to.push_back(it->second);
      in_field.erase(it);
    }
    for (const auto& [name, p] : in_field) r.warnings.push_back(name + " is in the tracker's list only: left out");
  } else {
    if (ct.size() != field.size())
      return invalid("without unique names the fiducials pair by order, but the CT has " + std::to_string(ct.size()) +
                     " and the tracker " + std::to_string(field.size()));
    for (std::size_t i = 0; i < ct.size(); ++i) {
      r.names.push_back(ct[i].name.empty() ? std::to_string(i + 1) : ct[i].name);
      from.push_back(ct[i].position_mm), to.push_back(field[i].position_mm);
    }
  }
  if (o.fle_rms_mm && !(*o.fle_rms_mm > 0 && std::isfinite(*o.fle_rms_mm)))
    return invalid("the fiducial localisation error must be a positive number of mm");
  const Extent shape = extent(from);
  if (from.size() >= 3 && shape.sigma(1) < o.collinear_ratio * shape.sigma(0))
    return Error{ErrorKind::ill_conditioned,
                 sentence("the fiducials are nearly on one line (their second extent is %.1f %% of the "
                          "first): the rotation about it is not determined; add fiducials off that line",
                          100 * shape.sigma(1) / std::max(shape.sigma(0), 1e-300))};
  auto fit = rigid_fit(from, to);
  if (!fit) return fit.error();
  r.T_field_ct = fit.value();
  const std::size_t n = from.size();
  double sum2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    r.residual_mm.push_back((r.T_field_ct.apply(from[i]) - to[i]).norm());
    sum2 += r.residual_mm.back() * r.residual_mm.back();
  }
  r.fre_rms_mm = std::sqrt(sum2 / static_cast<double>(n));
  if (n >= 4)
    for (std::size_t i = 0; i < n; ++i) {
      std::vector<Eigen::Vector3d> f, t;
      for (std::size_t j = 0; j < n; ++j)
        if (j != i) f.push_back(from[j]), t.push_back(to[j]);
      auto without = rigid_fit(f, t);
      r.leave_one_out_mm.push_back(without ? (without.value().apply(from[i]) - to[i]).norm() : INFINITY);
    }
  r.fle_estimated = !o.fle_rms_mm;
  r.fle_rms_mm =
      o.fle_rms_mm ? *o.fle_rms_mm : r.fre_rms_mm * std::sqrt(static_cast<double>(n) / static_cast<double>(n - 2));
  if (n < o.recommended_fiducials)
    r.warnings.push_back(std::to_string(n) + " fiducials: " + std::to_string(o.recommended_fiducials) +
                         " or more, spread around the target, make the registration checkable (leave-one-out) and the "
                         "FLE estimate meaningful");
  if (shape.sigma(1) < o.thin_ratio * shape.sigma(0))
    r.warnings.push_back("the fiducials are nearly collinear: targets away from their line get large errors");
  else if (shape.sigma(2) < o.thin_ratio * shape.sigma(0))
    r.warnings.push_back("the fiducials are nearly coplanar: targets away from their plane get larger errors");
  if (!r.leave_one_out_mm.empty()) {
    const double m = median(r.leave_one_out_mm);
    for (std::size_t i = 0; i < n; ++i)
      if (r.leave_one_out_mm[i] > o.outlier_factor * m && r.leave_one_out_mm[i] > 1.0)
        r.warnings.push_back(r.names[i] +
                             sentence(" disagrees with the others: %.1f mm off when left out (the median is %.1f mm); "
                                      "check its localisation",
                                      r.leave_one_out_mm[i], m));
  }
  double span = 0;
  for (const auto& p : from) span = std::max(span, (p - shape.centroid).norm());
  for (const auto& t : targets) {
    if (!t.position_mm.allFinite()) return invalid("target " + t.name + " is not finite");
    TargetPrediction p{t.name, t.position_mm, r.T_field_ct.apply(t.position_mm),
                       predicted_tre_mm(from, t.position_mm, r.fle_rms_mm),
                       (t.position_mm - shape.centroid).norm() > o.outside_factor * span};
    if (p.outside)
      r.warnings.push_back(t.name +
                           sentence(" is %.0f mm from the fiducials' centre, beyond their span (%.0f mm): its error is "
                                    "extrapolated",
                                    (t.position_mm - shape.centroid).norm(), span));
    r.targets.push_back(p);
  }
  return r;
}

}  // namespace lapnav::core::registration
