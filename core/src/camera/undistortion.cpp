#include "lapnav/core/camera/undistortion.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace lapnav::core {

CameraModel pinhole_of(const CameraModel& lens) {
  CameraModel c;
  c.width = lens.width, c.height = lens.height;
  c.fx = lens.fx, c.fy = lens.fy, c.cx = lens.cx, c.cy = lens.cy, c.skew = lens.skew;
  return c;
}

Eigen::Vector2d undistortion_source(const CameraModel& lens, const CameraModel& corrected,
                                    const Eigen::Vector2d& corrected_pixel) {
  return lens.to_pixel(lens.distort(corrected.from_pixel(corrected_pixel)));
}

UndistortionMap make_undistortion_map(const CameraModel& lens, const CameraModel& corrected) {
  UndistortionMap m;
  m.width = corrected.width, m.height = corrected.height;
  const std::size_t n = static_cast<std::size_t>(m.width) * m.height;
  m.source_x.resize(n), m.source_y.resize(n);
  for (std::uint32_t v = 0; v < m.height; ++v)
    for (std::uint32_t u = 0; u < m.width; ++u) {
      const Eigen::Vector2d s = undistortion_source(lens, corrected, {u, v});
      m.source_x[static_cast<std::size_t>(v) * m.width + u] = static_cast<float>(s.x());
      m.source_y[static_cast<std::size_t>(v) * m.width + u] = static_cast<float>(s.y());
    }
  return m;
}

GridError grid_error(const CameraModel& lens, const CameraModel& corrected, int n) {
  // Vertices span the image's outer pixel edges, as the quads covering the screen do.
  const double w = corrected.width, h = corrected.height;
  std::vector<Eigen::Vector2d> vertex(static_cast<std::size_t>((n + 1) * (n + 1)));
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i)
      vertex[static_cast<std::size_t>(j * (n + 1) + i)] =
          undistortion_source(lens, corrected, {-0.5 + w * i / n, -0.5 + h * j / n});
  GridError e;
  double sum2 = 0;
  for (std::uint32_t v = 0; v < corrected.height; ++v)
    for (std::uint32_t u = 0; u < corrected.width; ++u) {
      const double gx = (u + 0.5) / w * n, gy = (v + 0.5) / h * n;
      const int i = std::min(static_cast<int>(gx), n - 1), j = std::min(static_cast<int>(gy), n - 1);
      const double fx = gx - i, fy = gy - j;
      const auto at = [&](int a, int b) { return vertex[static_cast<std::size_t>(b * (n + 1) + a)]; };
      const Eigen::Vector2d interpolated =
          (1 - fy) * ((1 - fx) * at(i, j) + fx * at(i + 1, j)) + fy * ((1 - fx) * at(i, j + 1) + fx * at(i + 1, j + 1));
      const double d = (interpolated - undistortion_source(lens, corrected, {u, v})).norm();
      e.max_px = std::max(e.max_px, d);
      sum2 += d * d;
    }
  e.rms_px = std::sqrt(sum2 / (w * h));
  return e;
}

double invertible_radius(const CameraModel& lens, double limit) {
  // The image radius r_d along the axis as the ray's angle theta off the optical axis grows
  // (tangential terms are small beside it): the first theta where it stops increasing, or
  // where it passes the limit. A fisheye images the rays up to 90 deg, at r_d(pi/2).
  const auto rd = [&](double theta) { return lens.distort({std::tan(theta), 0}).x(); };
  constexpr double kStep = 1e-4, kRightAngle = std::numbers::pi / 2;
  for (double t = kStep; t + kStep < kRightAngle; t += kStep) {
    if (rd(t) >= limit) return limit;
    if (!(rd(t + kStep) > rd(t))) return rd(t);
  }
  return std::min(limit, rd(kRightAngle - kStep));
}

double beyond_the_image(const CameraModel& lens) {
  const double u = std::max(lens.cx + 0.5, lens.width - 0.5 - lens.cx),
               v = std::max(lens.cy + 0.5, lens.height - 0.5 - lens.cy);
  return 1.5 * std::hypot(u / lens.fx, v / lens.fy);
}

}  // namespace lapnav::core
