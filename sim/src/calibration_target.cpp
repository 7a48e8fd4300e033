#include "lapnav/sim/calibration_target.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <optional>
#include <random>

#include "lapnav/core/calib/charuco.hpp"
#include "lapnav/core/check.hpp"
#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/sim/calibration_scenes.hpp"
#include "lapnav/sim/test_pattern.hpp"

namespace lapnav::sim {
namespace {

using core::calib::PatternKind;

constexpr double kBlack = 30, kWhite = 220, kGrey = 128;

// The pattern's extent in the target frame, [x0, x1) x [y0, y1), margin included.
struct Extent {
  double x0, x1, y0, y1;
};

Extent extent(const CalibrationTarget& t) {
  const double s = t.pattern.spacing_mm;
  if (t.pattern.kind == PatternKind::chessboard)
    return {-2 * s, (t.pattern.cols + 1) * s, -2 * s, (t.pattern.rows + 1) * s};
  if (t.pattern.kind == PatternKind::charuco) return {-s, (t.pattern.cols + 1) * s, -s, (t.pattern.rows + 1) * s};
  const double last_x = (2 * (t.pattern.cols - 1) + (t.pattern.rows > 1 ? 1 : 0)) * s;
  return {-s, last_x + s, -s, (t.pattern.rows - 1) * s + s};
}

// The shade of target point (x, y); `charuco` is the board's artwork when it is one.
double pattern_shade(const CalibrationTarget& t, const core::calib::CharucoArtwork* charuco, double x, double y) {
  const Extent e = extent(t);
  if (x < e.x0 || x >= e.x1 || y < e.y0 || y >= e.y1) return kGrey;
  if (charuco) return core::calib::charuco_black(*charuco, x, y) ? kBlack : kWhite;
  const double s = t.pattern.spacing_mm;
  if (t.pattern.kind == PatternKind::chessboard) {
    const double a = std::floor(x / s), c = std::floor(y / s);
    if (a >= -1 && a < t.pattern.cols && c >= -1 && c < t.pattern.rows)
      return (static_cast<long>(a + c) & 1) ? kWhite : kBlack;
    return kWhite;  // the margin
  }
  // Circle grid: the nearest centre lies in row floor(y/s) or the next; in row j the centres
  // sit at x = (2i + j mod 2) s.
  const double r = 0.5 * t.circle_diameter_mm;
  for (long j = static_cast<long>(std::floor(y / s)); j <= static_cast<long>(std::floor(y / s)) + 1; ++j) {
    if (j < 0 || j >= t.pattern.rows) continue;
    const long i = std::lround((x / s - static_cast<double>(j & 1)) / 2);
    if (i < 0 || i >= t.pattern.cols) continue;
    const double dx = x - static_cast<double>(2 * i + (j & 1)) * s, dy = y - static_cast<double>(j) * s;
    if (dx * dx + dy * dy < r * r) return kBlack;
  }
  return kWhite;
}

}  // namespace

std::vector<Eigen::Vector2d> target_points_px(const CalibrationTarget& t, const core::CameraModel& cam) {
  std::vector<Eigen::Vector2d> out;
  for (const auto& p : core::calib::pattern_points_mm(t.pattern))
    out.push_back(cam.project(t.T_camera_target.apply(p)).value_or(Eigen::Vector2d::Constant(NAN)));
  return out;
}

LensRays::LensRays(const core::CameraModel& cam)
    : width_(cam.width), height_(cam.height), corners_(static_cast<std::size_t>(cam.width + 1) * (cam.height + 1)) {
  // Each inversion starts from its neighbour's result: the last corner's, or at a row's start
  // the row above's first.
  Eigen::Vector2d row_start = Eigen::Vector2d::Constant(NAN);  // NaN: none, start from the point itself
  for (std::uint32_t v = 0; v <= height_; ++v) {
    Eigen::Vector2d last = row_start;
    for (std::uint32_t u = 0; u <= width_; ++u) {
      const Eigen::Vector2d xd = cam.from_pixel({u - 0.5, v - 0.5});
      const auto xu = cam.undistort(xd, last.allFinite() ? last : xd);
      last = xu.value_or(Eigen::Vector2d::Constant(NAN));
      if (u == 0) row_start = last;
      corners_[static_cast<std::size_t>(v) * (width_ + 1) + u] =
          xu ? Eigen::Vector3d(xu->x(), xu->y(), 1.0).normalized() : Eigen::Vector3d::Constant(NAN);
    }
  }
}

std::optional<Eigen::Vector3d> LensRays::at(double px, double py) const {
  if (width_ == 0 || height_ == 0) return std::nullopt;  // an image of no pixels has no cells
  const double x = std::clamp(px + 0.5, 0.0, static_cast<double>(width_));
  const double y = std::clamp(py + 0.5, 0.0, static_cast<double>(height_));
  const auto u = std::min(static_cast<std::uint32_t>(x), width_ - 1),
             v = std::min(static_cast<std::uint32_t>(y), height_ - 1);
  const double a = x - u, b = y - v;
  const std::size_t i = static_cast<std::size_t>(v) * (width_ + 1) + u, below = i + width_ + 1;
  // Written out: this runs for every sample, and unoptimised builds pay for Eigen's temporaries.
  const double w00 = (1 - a) * (1 - b), w01 = a * (1 - b), w10 = (1 - a) * b, w11 = a * b;
  double d[3];
  for (int k = 0; k < 3; ++k)
    d[k] = w00 * corners_[i][k] + w01 * corners_[i + 1][k] + w10 * corners_[below][k] + w11 * corners_[below + 1][k];
  const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  if (!std::isfinite(n)) return std::nullopt;
  return Eigen::Vector3d(d[0] / n, d[1] / n, d[2] / n);
}

void render_target(const CalibrationTarget& t, const core::CameraModel& cam, std::vector<std::uint8_t>& rgb) {
  render_target(t, LensRays(cam), rgb);
}

void render_target(const CalibrationTarget& t, const LensRays& rays, std::vector<std::uint8_t>& rgb) {
  const std::uint32_t width = rays.width(), height = rays.height();
  rgb.assign(static_cast<std::size_t>(width) * height * 3, 0);
  std::optional<core::calib::CharucoArtwork> charuco;
  if (t.pattern.kind == PatternKind::charuco) {
    auto artwork = core::calib::charuco_artwork(t.pattern);
    LAPNAV_CHECK(artwork.ok(),
                 "a ChArUco target without artwork: " + (artwork ? std::string() : artwork.error().message));
    charuco = std::move(artwork.value());
  }
  const core::Pose T_target_camera = t.T_camera_target.inverse();
  // The ray o + k d in the target frame meets z = 0 at k = -o.z / d.z.
  const Eigen::Vector3d origin = T_target_camera.translation_mm;
  const Eigen::Matrix3d rotation = T_target_camera.rotation.toRotationMatrix();  // once, not per sample
  auto shade = [&](double px, double py) {
    const auto ray = rays.at(px, py);
    if (!ray) return kGrey;
    const Eigen::Vector3d d = rotation * *ray;
    const double k = -origin.z() / d.z();
    if (!(k > 0)) return kGrey;
    const Eigen::Vector3d p = origin + k * d;
    return pattern_shade(t, charuco ? &*charuco : nullptr, p.x(), p.y());
  };
  // Mean over an n x n grid of sample points inside pixel (u, v).
  auto coverage = [&](std::uint32_t u, std::uint32_t v, int n) {
    double sum = 0;
    for (int sy = 0; sy < n; ++sy)
      for (int sx = 0; sx < n; ++sx) sum += shade(u + (sx + 0.5) / n - 0.5, v + (sy + 0.5) / n - 0.5);
    return sum / (n * n);
  };
  // Adaptive: a pixel is uniform when the (S + 1) x (S + 1) lattice over it, its corners and
  // edges included, is one shade. An edge that crosses the pixel crosses its boundary, so
  // such a pixel is never taken for uniform (a lattice of centres misses edges that pass near
  // the border, which biases features by up to 1 / 2S px). Other pixels are sampled 4S x 4S.
  // Corner shades are shared between neighbours: two rows of them are kept.
  if (t.draft) {
    for (std::uint32_t v = 0; v < height; ++v)
      for (std::uint32_t u = 0; u < width; ++u) {
        std::uint8_t* p = &rgb[(static_cast<std::size_t>(v) * width + u) * 3];
        p[0] = p[1] = p[2] = static_cast<std::uint8_t>(std::lround(shade(u, v)));
      }
    return;
  }
  const int s_coarse = std::max(1, t.supersample), fine = std::max(8, 4 * s_coarse);
  std::vector<double> top(width + 1), bottom(width + 1);
  for (std::uint32_t u = 0; u <= width; ++u) top[u] = shade(u - 0.5, -0.5);
  for (std::uint32_t v = 0; v < height; ++v) {
    for (std::uint32_t u = 0; u <= width; ++u) bottom[u] = shade(u - 0.5, v + 0.5);
    for (std::uint32_t u = 0; u < width; ++u) {
      const double first = top[u];
      bool uniform = top[u + 1] == first && bottom[u] == first && bottom[u + 1] == first;
      for (int sy = 0; sy <= s_coarse && uniform; ++sy)
        for (int sx = 0; sx <= s_coarse && uniform; ++sx) {
          if ((sx == 0 || sx == s_coarse) && (sy == 0 || sy == s_coarse)) continue;  // a corner: done
          uniform = shade(u - 0.5 + static_cast<double>(sx) / s_coarse, v - 0.5 + static_cast<double>(sy) / s_coarse) ==
                    first;
        }
      const double value = uniform ? first : coverage(u, v, fine);
      const auto g = static_cast<std::uint8_t>(std::lround(value));
      std::uint8_t* p = &rgb[(static_cast<std::size_t>(v) * width + u) * 3];
      p[0] = p[1] = p[2] = g;
    }
    std::swap(top, bottom);
  }
}

namespace {

// The same lens, scaled to the frame size asked for.
core::CameraModel scaled_to(const core::CameraModel& camera, const v4l2_pix_format& fmt) {
  core::CameraModel cam = camera;
  const double sx = static_cast<double>(fmt.width) / camera.width, sy = static_cast<double>(fmt.height) / camera.height;
  cam.width = fmt.width, cam.height = fmt.height;
  cam.fx *= sx, cam.skew *= sx, cam.cx = (camera.cx + 0.5) * sx - 0.5;
  cam.fy *= sy, cam.cy = (camera.cy + 0.5) * sy - 0.5;
  return cam;
}

// A rendering encoded in the card's format, kept while the format and pose stay the same;
// the lens's rays, while the format does.
struct EncodedFrame {
  v4l2_pix_format fmt{};
  core::Pose pose;
  bool valid = false;
  std::optional<LensRays> rays;  // the lens scaled to fmt
  std::vector<std::uint8_t> rgb, encoded;
  std::size_t used = 0;

  std::size_t paint(const CalibrationTarget& target, const core::CameraModel& camera, const v4l2_pix_format& f,
                    std::span<std::uint8_t> image) {
    const bool same = valid && fmt.width == f.width && fmt.height == f.height && fmt.pixelformat == f.pixelformat &&
                      pose.rotation.coeffs() == target.T_camera_target.rotation.coeffs() &&
                      pose.translation_mm == target.T_camera_target.translation_mm;
    if (!same) {
      if (!rays || rays->width() != f.width || rays->height() != f.height) rays.emplace(scaled_to(camera, f));
      render_target(target, *rays, rgb);
      encoded.resize(f.sizeimage);
      used = encode_rgb(rgb, f, encoded);
      fmt = f, pose = target.T_camera_target, valid = true;
    }
    const std::size_t n = std::min(image.size(), used);
    std::copy_n(encoded.begin(), n, image.begin());
    return n;
  }
};

}  // namespace

FramePainter target_painter(CalibrationTarget target, core::CameraModel camera) {
  auto cache = std::make_shared<EncodedFrame>();
  return [cache, target, camera](std::span<std::uint8_t> image, const v4l2_pix_format& fmt, std::uint32_t,
                                 std::int64_t) { return cache->paint(target, camera, fmt, image); };
}

HandheldPose handheld_pose(const CalibrationTarget& target, const core::CameraModel& camera, const HandheldMotion& m,
                           double t_s) {
  const double period = m.hold_s + m.move_s;
  const auto k = static_cast<unsigned>(std::floor(std::max(0.0, t_s) / period));
  const auto station = [&](unsigned n) {
    std::mt19937 rng(m.seed * 1000003u + n);
    CalibrationTarget t = target;
    // A pose with every feature in view; after 1000 draws (a pattern too large for the
    // image) the last one, partly out of view, as a technician's would be.
    for (int tries = 0; tries < 1000; ++tries) {
      t.T_camera_target = random_target_pose(rng, target.pattern, m.tilt_max_deg, 1.0);
      bool inside = true;
      for (const auto& px : target_points_px(t, camera))
        inside = inside && px.x() > 10 && px.y() > 10 && px.x() < camera.width - 11.0 && px.y() < camera.height - 11.0;
      if (inside) break;
    }
    return t.T_camera_target;
  };
  const double into = t_s - k * period;
  const core::Pose from = station(k);
  if (into < m.hold_s) return {from, true};
  const double a = (into - m.hold_s) / m.move_s;
  const core::Pose to = station(k + 1);
  return {{from.rotation.slerp(a, to.rotation), (1 - a) * from.translation_mm + a * to.translation_mm}, false};
}

FramePainter handheld_target_painter(CalibrationTarget target, core::CameraModel camera, HandheldMotion motion) {
  struct State {
    std::int64_t t0_ns = -1;
    EncodedFrame frame;
  };
  auto state = std::make_shared<State>();
  return [state, target, camera, motion](std::span<std::uint8_t> image, const v4l2_pix_format& fmt, std::uint32_t,
                                         std::int64_t t_ns) {
    if (state->t0_ns < 0) state->t0_ns = t_ns;
    const auto pose = handheld_pose(target, camera, motion, static_cast<double>(t_ns - state->t0_ns) * 1e-9);
    CalibrationTarget t = target;
    t.T_camera_target = pose.T_camera_target;
    t.supersample = motion.supersample;
    t.draft = !pose.still;
    return state->frame.paint(t, camera, fmt, image);
  };
}

core::CameraModel default_sim_camera(std::uint32_t w, std::uint32_t h) {
  core::CameraModel c;
  c.width = w, c.height = h;
  c.fx = c.fy = 0.9 * w;
  c.cx = 0.5 * w - 0.5 + 3.2;  // a principal point a little off centre, as real ones are
  c.cy = 0.5 * h - 0.5 - 2.1;
  c.k1 = -0.25, c.k2 = 0.08, c.p1 = 0.001, c.p2 = -0.0005;
  return c;
}

core::CameraModel default_sim_fisheye(std::uint32_t w, std::uint32_t h) {
  core::CameraModel c = default_sim_camera(w, h);
  c.distortion = core::DistortionModel::fisheye;
  c.fx = c.fy = 0.46 * w;
  c.k1 = 0.03, c.k2 = -0.01, c.k3 = 0.002, c.k4 = 0, c.p1 = c.p2 = 0;
  return c;
}

namespace {
// 300 mm in front, tilted 25 deg about x and 15 deg about y, the pattern's centre on the axis.
core::Pose facing_camera(const Eigen::Vector3d& centre_mm) {
  constexpr double deg = std::numbers::pi / 180;
  const Eigen::Quaterniond r = core::quaternion_from_euler_zyx(0.1, 15 * deg, 25 * deg);
  return {r, Eigen::Vector3d(0, 0, 300) - r * centre_mm};
}
}  // namespace

CalibrationTarget default_sim_chessboard() {
  CalibrationTarget t;
  t.T_camera_target = facing_camera({4 * t.pattern.spacing_mm, 2.5 * t.pattern.spacing_mm, 0});
  return t;
}

CalibrationTarget default_sim_circle_grid() {
  CalibrationTarget t;  // OpenCV's 4 x 11 asymmetric grid
  t.pattern.kind = PatternKind::asymmetric_circles;
  t.pattern.cols = 4, t.pattern.rows = 11;
  t.pattern.spacing_mm = 15, t.circle_diameter_mm = 10;
  t.T_camera_target = facing_camera({3.5 * t.pattern.spacing_mm, 5 * t.pattern.spacing_mm, 0});
  return t;
}

CalibrationTarget default_sim_charuco() {
  CalibrationTarget t;
  t.pattern.kind = PatternKind::charuco;
  t.pattern.cols = 7, t.pattern.rows = 5;
  t.pattern.spacing_mm = 30, t.pattern.marker_mm = 22;
  t.T_camera_target = facing_camera({3.5 * t.pattern.spacing_mm, 2.5 * t.pattern.spacing_mm, 0});
  return t;
}

}  // namespace lapnav::sim
