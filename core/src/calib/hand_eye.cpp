#include "lapnav/core/calib/hand_eye.hpp"
#include "lapnav/core/sentence.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "lapnav/core/calib/least_squares.hpp"
#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::core::calib {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

struct Motion {
  Pose a, b;  // A X = X B
};

// The station pairs that turn enough to say something about X (both sides must agree on the
// angle, which they do up to noise).
std::vector<Motion> motions(const std::vector<HandEyeStation>& s, const HandEyeOptions& o) {
  std::vector<Motion> out;
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = i + 1; j < s.size(); ++j) {
      Motion m{s[j].T_field_sensor.inverse() * s[i].T_field_sensor,
               s[j].T_camera_target * s[i].T_camera_target.inverse()};
      if (so3_log(m.a.rotation).norm() >= o.min_pair_rotation_deg * kDeg) out.push_back(m);
    }
  return out;
}

// The spread of the motions' rotation axes (in the sensor's frame): from the eigenvalues of
// their scatter, the angle s such that with every axis within s of one line the second
// eigenvalue is sin^2(s) of the first; and the direction turned about least.
struct AxisSpread {
  double deg = 0;
  Eigen::Vector3d least_turned = Eigen::Vector3d::UnitZ();
};

AxisSpread axis_spread(const std::vector<Motion>& m) {
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& x : m) {
    const Eigen::Vector3d n = so3_log(x.a.rotation).normalized();
    scatter += n * n.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
  const Eigen::Vector3d ev = eigen.eigenvalues();  // ascending
  return {std::asin(std::sqrt(std::clamp(ev(1) / ev(2), 0.0, 1.0))) / kDeg, eigen.eigenvectors().col(0)};
}

// X is determined only if the motions turn enough, about at least two distinct axes.
Status check_motions(const std::vector<HandEyeStation>& s, const std::vector<Motion>& m, const HandEyeOptions& o) {
  if (s.size() < 3)
    return Error{ErrorKind::ill_conditioned,
                 "hand-eye calibration needs at least 3 stations, got " + std::to_string(s.size())};
  for (std::size_t i = 0; i < s.size(); ++i)
    if (!s[i].T_field_sensor.is_finite() || !s[i].T_camera_target.is_finite())
      return invalid("station " + std::to_string(i) + " is not a finite pose pair");
  double largest = 0;
  for (const auto& x : m) largest = std::max(largest, so3_log(x.a.rotation).norm());
  if (largest < o.min_rotation_deg * kDeg) {
    double any = 0;
    for (std::size_t i = 1; i < s.size(); ++i)
      any = std::max(any, angle_between(s[0].T_field_sensor.rotation, s[i].T_field_sensor.rotation));
    return Error{
        ErrorKind::ill_conditioned,
        sentence("the laparoscope turned at most %.1f deg between stations; turn it at least %.0f deg between views",
                 any / kDeg, o.min_rotation_deg)};
  }
  const double spread = axis_spread(m).deg;
  if (spread < o.min_axis_spread_deg)
    return Error{ErrorKind::ill_conditioned,
                 sentence("every motion turns about one axis (within %.1f deg): the camera's offset along it is not "
                          "determined; tilt the laparoscope about a second axis",
                          spread)};
  return {};
}

// (4.14) for the translation, given the rotation: least squares over the motions.
Eigen::Vector3d solve_translation(const std::vector<Motion>& m, const Eigen::Matrix3d& rx) {
  Eigen::MatrixXd c(3 * static_cast<Eigen::Index>(m.size()), 3);
  Eigen::VectorXd d(c.rows());
  for (std::size_t k = 0; k < m.size(); ++k) {
    const auto row = static_cast<Eigen::Index>(3 * k);
    c.block<3, 3>(row, 0) = m[k].a.rotation.toRotationMatrix() - Eigen::Matrix3d::Identity();
    d.segment<3>(row) = rx * m[k].b.translation_mm - m[k].a.translation_mm;
  }
  return c.colPivHouseholderQr().solve(d);
}

Eigen::Quaterniond positive(const Eigen::Quaterniond& q) { return q.w() < 0 ? Eigen::Quaterniond(-q.coeffs()) : q; }

Pose tsai_lenz(const std::vector<Motion>& m) {
  // P = 2 sin(theta/2) n: twice the vector part of the quaternion with w >= 0. The rotation
  // taking P_B to P_A has Gibbs vector P' with skew(P_A + P_B) P' = P_B - P_A.
  Eigen::MatrixXd c(3 * static_cast<Eigen::Index>(m.size()), 3);
  Eigen::VectorXd d(c.rows());
  for (std::size_t k = 0; k < m.size(); ++k) {
    const Eigen::Vector3d pa = 2 * positive(m[k].a.rotation).vec(), pb = 2 * positive(m[k].b.rotation).vec();
    const auto row = static_cast<Eigen::Index>(3 * k);
    c.block<3, 3>(row, 0) = skew(pa + pb);
    d.segment<3>(row) = pb - pa;
  }
  const Eigen::Vector3d gibbs = c.colPivHouseholderQr().solve(d);  // tan(theta/2) n
  const Eigen::Quaterniond q = Eigen::Quaterniond(1, gibbs.x(), gibbs.y(), gibbs.z()).normalized();
  return {q, solve_translation(m, q.toRotationMatrix())};
}

Pose park_martin(const std::vector<Motion>& m) {
  // alpha = R_X beta for the log vectors: the rotation that best maps every beta onto its
  // alpha (Kabsch, by SVD; a reflection is never returned).
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (const auto& x : m) h += so3_log(x.a.rotation) * so3_log(x.b.rotation).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d fix = Eigen::Matrix3d::Identity();
  fix(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d r = svd.matrixU() * fix * svd.matrixV().transpose();
  return {Eigen::Quaterniond(r).normalized(), solve_translation(m, r)};
}

Pose daniilidis(const std::vector<Motion>& m) {
  // Dual quaternions (q, q' = t q / 2): a (x) = (x) b gives, per motion, six linear equations
  // in the eight numbers of x: [a - b, [a + b]x, 0, 0; a' - b', [a' + b']x, a - b, [a + b]x].
  Eigen::MatrixXd t(6 * static_cast<Eigen::Index>(m.size()), 8);
  t.setZero();
  for (std::size_t k = 0; k < m.size(); ++k) {
    const Eigen::Quaterniond qa = positive(m[k].a.rotation);
    Eigen::Quaterniond qb = m[k].b.rotation;
    if (qb.w() * qa.w() < 0) qb.coeffs() *= -1;  // the same sign of cos(theta/2) on both sides
    const auto dual = [](const Eigen::Quaterniond& q, const Eigen::Vector3d& tr) {
      return Eigen::Quaterniond(0.5 * (Eigen::Quaterniond(0, tr.x(), tr.y(), tr.z()) * q).coeffs());
    };
    const Eigen::Vector3d a = qa.vec(), b = qb.vec();
    const Eigen::Vector3d ad = dual(qa, m[k].a.translation_mm).vec(), bd = dual(qb, m[k].b.translation_mm).vec();
    const auto row = static_cast<Eigen::Index>(6 * k);
    t.block<3, 1>(row, 0) = a - b;
    t.block<3, 3>(row, 1) = skew(a + b);
    t.block<3, 1>(row + 3, 0) = ad - bd;
    t.block<3, 3>(row + 3, 1) = skew(ad + bd);
    t.block<3, 1>(row + 3, 4) = a - b;
    t.block<3, 3>(row + 3, 5) = skew(a + b);
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(t, Eigen::ComputeFullV);
  const Eigen::VectorXd v7 = svd.matrixV().col(6), v8 = svd.matrixV().col(7);
  const Eigen::Vector4d u1 = v7.head<4>(), w1 = v7.tail<4>(), u2 = v8.head<4>(), w2 = v8.tail<4>();
  // x = l1 v7 + l2 v8 with |q| = 1 and q . q' = 0: a quadratic in s = l1 / l2.
  const double qa = u1.dot(w1), qb = u1.dot(w2) + u2.dot(w1), qc = u2.dot(w2);
  double s = 0;
  if (std::abs(qa) < 1e-15) {
    s = -qc / qb;
  } else {
    const double disc = std::sqrt(std::max(0.0, qb * qb - 4 * qa * qc));
    const double s1 = (-qb + disc) / (2 * qa), s2 = (-qb - disc) / (2 * qa);
    const auto norm2 = [&](double x) { return x * x * u1.dot(u1) + 2 * x * u1.dot(u2) + u2.dot(u2); };
    s = norm2(s1) > norm2(s2) ? s1 : s2;
  }
  const double l2 = 1 / std::sqrt(s * s * u1.dot(u1) + 2 * s * u1.dot(u2) + u2.dot(u2)), l1 = s * l2;
  const Eigen::Vector4d q = l1 * u1 + l2 * u2, qd = l1 * w1 + l2 * w2;
  const Eigen::Quaterniond rot(q(0), q(1), q(2), q(3));
  const Eigen::Quaterniond dual(qd(0), qd(1), qd(2), qd(3));
  const Eigen::Quaterniond tq(2 * (dual * rot.conjugate()).coeffs());
  return {rot.normalized(), tq.vec()};
}

Pose closed_form(HandEyeMethod method, const std::vector<Motion>& m) {
  switch (method) {
    case HandEyeMethod::tsai_lenz: return tsai_lenz(m);
    case HandEyeMethod::park_martin: return park_martin(m);
    case HandEyeMethod::daniilidis: return daniilidis(m);
  }
  return {};
}

// The stations' rotation closures log(R_Y^-1 R_N R_X R_E), stacked.
Eigen::VectorXd rotation_closures(const std::vector<HandEyeStation>& s, const Eigen::Quaterniond& x,
                                  const Eigen::Quaterniond& y) {
  Eigen::VectorXd r(3 * static_cast<Eigen::Index>(s.size()));
  for (std::size_t i = 0; i < s.size(); ++i)
    r.segment<3>(static_cast<Eigen::Index>(3 * i)) =
        so3_log(y.conjugate() * s[i].T_field_sensor.rotation * x * s[i].T_camera_target.rotation);
  return r;
}

// R_Y from R_X: the average of R_N R_X R_E over the stations.
Eigen::Quaterniond target_rotation(const std::vector<HandEyeStation>& s, const Eigen::Quaterniond& x) {
  std::vector<Eigen::Quaterniond> r;
  for (const auto& st : s) r.push_back(st.T_field_sensor.rotation * x * st.T_camera_target.rotation);
  auto avg = average_rotation(r);
  return avg ? avg.value() : r.front();
}

// Stage 1: R_X and R_Y together by Gauss-Newton (Levenberg-damped, numeric Jacobian) on the
// rotation closures. Every station's closure carries the tracker's and the camera's angular
// noise alike, so plain least squares is the maximum-likelihood fit; pairwise AX = XB uses
// each station in many pairs and weighs them unevenly.
std::pair<Eigen::Quaterniond, Eigen::Quaterniond> refine_rotation(const std::vector<HandEyeStation>& s,
                                                                  const Eigen::Quaterniond& x0) {
  using Rotations = std::pair<Eigen::Quaterniond, Eigen::Quaterniond>;
  return levenberg_marquardt(
      Rotations{x0, target_rotation(s, x0)}, Eigen::VectorXd::Constant(6, 1e-7),
      [&](const Rotations& q) { return rotation_closures(s, q.first, q.second); },
      [](const Rotations& q, const Eigen::VectorXd& d) {
        return Rotations{(so3_exp(d.head<3>()) * q.first).normalized(), (so3_exp(d.tail<3>()) * q.second).normalized()};
      },
      30, 1e-15);
}

// Stage 2: given the rotations, the closures' translations are linear in t_X and t_Y:
//   R_N t_X - t_Y = -(t_N + R_N R_X t_E)   for every station.
std::pair<Pose, Pose> solve_translations(const std::vector<HandEyeStation>& s, const Eigen::Quaterniond& x,
                                         const Eigen::Quaterniond& y) {
  Eigen::MatrixXd a(3 * static_cast<Eigen::Index>(s.size()), 6);
  Eigen::VectorXd b(a.rows());
  const Eigen::Matrix3d rx = x.toRotationMatrix();
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto row = static_cast<Eigen::Index>(3 * i);
    const Eigen::Matrix3d rn = s[i].T_field_sensor.rotation.toRotationMatrix();
    a.block<3, 3>(row, 0) = rn;
    a.block<3, 3>(row, 3) = -Eigen::Matrix3d::Identity();
    b.segment<3>(row) = -(s[i].T_field_sensor.translation_mm + rn * rx * s[i].T_camera_target.translation_mm);
  }
  const Eigen::VectorXd t = a.colPivHouseholderQr().solve(b);
  return {Pose{x, t.head<3>()}, Pose{y, t.tail<3>()}};
}

// Stage 3, maximum likelihood: X and Y together on the full closures xi_i = log(Y^-1 N_i X E_i)
// (rotation, translation), each whitened by its own covariance. The tracker's noise (on N_i,
// in the field frame) and the camera's (on E_i, in the camera frame) reach the closure through
// the lever arms, so that covariance is J_N S_N J_N^T + J_E S_E J_E^T, with the Jacobians
// taken numerically at the current estimate.
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// A reading's error: its orientation turned by d_rot (in its "to" frame), its position moved
// by d_t; the position is not swung about the frame's origin.
Pose perturb(const Pose& p, const Vec6& d) {
  return {(so3_exp(d.head<3>()) * p.rotation).normalized(), p.translation_mm + d.tail<3>()};
}

Vec6 closure(const Pose& y_inv, const Pose& n, const Pose& x, const Pose& e) {
  const Pose d = y_inv * n * x * e;
  Vec6 v;
  v << so3_log(d.rotation), d.translation_mm;
  return v;
}

struct Whitened {
  std::vector<Mat6> w;  // per station: W with W^T W = covariance^-1
};

Whitened whiten(const std::vector<HandEyeStation>& s, const Pose& x, const Pose& y, const HandEyeNoise& noise) {
  Vec6 sn, se;
  sn << Eigen::Vector3d::Constant(noise.tracker_deg * kDeg), Eigen::Vector3d::Constant(noise.tracker_mm);
  se << Eigen::Vector3d::Constant(noise.camera_deg * kDeg), Eigen::Vector3d::Constant(noise.camera_mm);
  const Pose y_inv = y.inverse();
  Whitened out;
  for (const auto& st : s) {
    Mat6 jn, je;
    for (int k = 0; k < 6; ++k) {
      Vec6 d = Vec6::Zero();
      d(k) = k < 3 ? 1e-7 : 1e-5;
      jn.col(k) = (closure(y_inv, perturb(st.T_field_sensor, d), x, st.T_camera_target) -
                   closure(y_inv, perturb(st.T_field_sensor, -d), x, st.T_camera_target)) /
                  (2 * d(k));
      je.col(k) = (closure(y_inv, st.T_field_sensor, x, perturb(st.T_camera_target, d)) -
                   closure(y_inv, st.T_field_sensor, x, perturb(st.T_camera_target, -d))) /
                  (2 * d(k));
    }
    const Mat6 cov =
        jn * sn.cwiseAbs2().asDiagonal() * jn.transpose() + je * se.cwiseAbs2().asDiagonal() * je.transpose();
    const Mat6 l = cov.llt().matrixL();
    out.w.push_back(l.inverse());  // (L^-1)^T L^-1 = cov^-1
  }
  return out;
}

Eigen::VectorXd whitened_closures(const std::vector<HandEyeStation>& s, const Pose& x, const Pose& y,
                                  const Whitened& w) {
  Eigen::VectorXd r(6 * static_cast<Eigen::Index>(s.size()));
  const Pose y_inv = y.inverse();
  for (std::size_t i = 0; i < s.size(); ++i)
    r.segment<6>(static_cast<Eigen::Index>(6 * i)) =
        w.w[i] * closure(y_inv, s[i].T_field_sensor, x, s[i].T_camera_target);
  return r;
}

std::pair<Pose, Pose> refine_jointly(const std::vector<HandEyeStation>& s, Pose x, Pose y, const HandEyeNoise& noise) {
  using Poses = std::pair<Pose, Pose>;
  Eigen::VectorXd h(12);
  h << Eigen::Vector3d::Constant(1e-7), Eigen::Vector3d::Constant(1e-5), Eigen::Vector3d::Constant(1e-7),
      Eigen::Vector3d::Constant(1e-5);
  Poses p{x, y};
  for (int outer = 0; outer < 3; ++outer) {  // the weights depend on the estimate; a few passes settle them
    const Whitened w = whiten(s, p.first, p.second, noise);
    p = levenberg_marquardt(
        p, h, [&](const Poses& q) { return whitened_closures(s, q.first, q.second, w); },
        [](const Poses& q, const Eigen::VectorXd& d) {
          return Poses{perturb(q.first, d.head<6>()), perturb(q.second, d.tail<6>())};
        },
        20, 1e-12);
  }
  return p;
}

// Closure errors Y^-1 N_i X E_i: translation (mm) and rotation (deg) per station.
struct Closure {
  std::vector<double> mm, deg;
};

Closure closure_errors(const std::vector<HandEyeStation>& s, const Pose& x, const Pose& y) {
  Closure c;
  const Pose y_inv = y.inverse();
  for (const auto& st : s) {
    const Pose d = y_inv * st.T_field_sensor * x * st.T_camera_target;
    c.deg.push_back(so3_log(d.rotation).norm() / kDeg);
    c.mm.push_back(d.translation_mm.norm());
  }
  return c;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}

// Closed forms, then the refinement from the one whose stations close best.
Result<std::pair<Pose, Pose>> solve_refined(const std::vector<HandEyeStation>& s, const HandEyeOptions& o,
                                            HandEyeMethod* initial = nullptr) {
  const auto m = motions(s, o);
  if (auto st = check_motions(s, m, o); !st) return st.error();
  double best = INFINITY;
  Pose x0;
  for (auto method : {HandEyeMethod::tsai_lenz, HandEyeMethod::park_martin, HandEyeMethod::daniilidis}) {
    const Pose x = closed_form(method, m);
    if (!x.is_finite()) continue;
    const double e = rotation_closures(s, x.rotation, target_rotation(s, x.rotation)).squaredNorm();
    if (e < best) {
      best = e, x0 = x;
      if (initial) *initial = method;
    }
  }
  if (!std::isfinite(best)) return Error{ErrorKind::ill_conditioned, "no closed-form hand-eye solution is finite"};
  const auto [rx, ry] = refine_rotation(s, x0.rotation);
  const auto [x, y] = solve_translations(s, rx, ry);
  const auto refined = refine_jointly(s, x, y, o.noise);
  if (!refined.first.is_finite() || !refined.second.is_finite())
    return Error{ErrorKind::ill_conditioned, "the hand-eye refinement did not converge to a finite result"};
  return refined;
}

}  // namespace

Result<Pose> solve_hand_eye(const std::vector<HandEyeStation>& s, HandEyeMethod method, const HandEyeOptions& o) {
  const auto m = motions(s, o);
  if (auto st = check_motions(s, m, o); !st) return st.error();
  const Pose x = closed_form(method, m);
  if (!x.is_finite()) return Error{ErrorKind::ill_conditioned, "the hand-eye solution is not finite"};
  return x;
}

Result<HandEyeCalibration> calibrate_hand_eye(const std::vector<HandEyeStation>& stations, const HandEyeOptions& o) {
  for (double v : {o.noise.tracker_mm, o.noise.tracker_deg, o.noise.camera_mm, o.noise.camera_deg})
    if (!(v > 0) || !std::isfinite(v))
      return invalid("the hand-eye noise model needs positive, finite standard deviations");
  HandEyeCalibration c;
  auto first = solve_refined(stations, o, &c.initial);
  if (!first) return first.error();
  // Stations that do not close with the others (a bad detection, a distorted reading) are set
  // aside once, if at least four remain.
  std::vector<HandEyeStation> kept;
  const Closure e = closure_errors(stations, first.value().first, first.value().second);
  const double mm = median(e.mm), deg = median(e.deg);
  for (std::size_t i = 0; i < stations.size(); ++i) {
    if (e.mm[i] > o.outlier_factor * mm + 0.1 || e.deg[i] > o.outlier_factor * deg + 0.05)
      c.set_aside.push_back(i);
    else
      kept.push_back(stations[i]);
  }
  auto solved = first;
  if (!c.set_aside.empty() && kept.size() >= 4) {
    solved = solve_refined(kept, o, &c.initial);
    if (!solved) return solved.error();
  } else {
    c.set_aside.clear();
    kept = stations;
  }
  c.T_sensor_camera = solved.value().first;
  c.T_field_target = solved.value().second;
  const auto used_motions = motions(kept, o);
  c.pairs = used_motions.size();
  const AxisSpread spread = axis_spread(used_motions);
  c.axis_spread_deg = spread.deg, c.least_turned_axis = spread.least_turned;
  const Closure fin = closure_errors(stations, c.T_sensor_camera, c.T_field_target);
  c.closure_mm = fin.mm, c.closure_deg = fin.deg;
  const Closure used = closure_errors(kept, c.T_sensor_camera, c.T_field_target);
  c.closure_rms_mm = rms(used.mm), c.closure_rms_deg = rms(used.deg);
  // Bootstrap: the same calibration on stations drawn with replacement.
  std::mt19937 rng(o.seed);
  std::uniform_int_distribution<std::size_t> pick(0, kept.size() - 1);
  double sum_angle2 = 0;
  Eigen::Vector3d sum_t2 = Eigen::Vector3d::Zero();
  int n = 0;
  for (int b = 0; b < o.bootstrap; ++b) {
    std::vector<HandEyeStation> draw;
    for (std::size_t k = 0; k < kept.size(); ++k) draw.push_back(kept[pick(rng)]);
    auto r = solve_refined(draw, o);
    if (!r) continue;  // a draw without enough distinct motion says nothing
    sum_angle2 += std::pow(angle_between(r.value().first.rotation, c.T_sensor_camera.rotation), 2);
    sum_t2 += (r.value().first.translation_mm - c.T_sensor_camera.translation_mm).cwiseAbs2();
    ++n;
  }
  if (n > 1) {
    c.rotation_sd_deg = std::sqrt(sum_angle2 / n) / kDeg;
    c.translation_sd_mm = (sum_t2 / n).cwiseSqrt();
  }
  return c;
}

}  // namespace lapnav::core::calib
