#include "lapnav/core/volume/nearest_surface.hpp"

#include <algorithm>
#include <cmath>

namespace lapnav::core {
namespace {

Eigen::Vector3d closest_point_on_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double length2 = ab.squaredNorm();
  return length2 > 0 ? a + std::clamp((p - a).dot(ab) / length2, 0.0, 1.0) * ab : a;
}

}  // namespace

Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                          const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;  // vertex region a
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;  // vertex region b
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;  // edge ab
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;  // vertex region c
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;  // edge ac
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);  // edge bc
  const double sum = va + vb + vc;
  if (!(sum > 0)) {  // a degenerate (zero-area) triangle: the nearest of its edges
    Eigen::Vector3d best = closest_point_on_segment(p, a, b);
    for (const Eigen::Vector3d& q : {closest_point_on_segment(p, b, c), closest_point_on_segment(p, c, a)})
      if ((q - p).squaredNorm() < (best - p).squaredNorm()) best = q;
    return best;
  }
  return a + (vb / sum) * ab + (vc / sum) * ac;  // the face
}

std::optional<SurfacePoint> nearest_surface_point(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  std::optional<SurfacePoint> best;
  double best2 = 0;
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    const Eigen::Vector3d q = closest_point_on_triangle(p, mesh.positions_mm[mesh.indices[t]].cast<double>(),
                                                        mesh.positions_mm[mesh.indices[t + 1]].cast<double>(),
                                                        mesh.positions_mm[mesh.indices[t + 2]].cast<double>());
    const double d2 = (q - p).squaredNorm();
    if (!best || d2 < best2) {
      best = SurfacePoint{q, 0, t / 3};
      best2 = d2;
    }
  }
  if (best) best->distance_mm = std::sqrt(best2);
  return best;
}

}  // namespace lapnav::core
