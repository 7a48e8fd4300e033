#include "lapnav/sim/chessboard_target.hpp"

#include <cmath>
#include <memory>

#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/sim/test_pattern.hpp"

namespace lapnav::sim {
namespace {
constexpr double kBlack = 30, kWhite = 220, kGrey = 128;
}

std::vector<Eigen::Vector2d> chessboard_corners_px(const ChessboardTarget& b, const core::CameraModel& cam) {
  std::vector<Eigen::Vector2d> out;
  for (int j = 0; j < b.inner_rows; ++j)
    for (int i = 0; i < b.inner_cols; ++i) {
      const auto px = cam.project(b.T_camera_board.apply(Eigen::Vector3d(i * b.square_mm, j * b.square_mm, 0)));
      out.push_back(px.value_or(Eigen::Vector2d::Constant(NAN)));
    }
  return out;
}

void render_chessboard(const ChessboardTarget& b, const core::CameraModel& cam, std::vector<std::uint8_t>& rgb) {
  rgb.assign(static_cast<std::size_t>(cam.width) * cam.height * 3, 0);
  const core::Pose T_board_camera = b.T_camera_board.inverse();
  // The ray o + t d in the board frame meets z = 0 at t = -o.z / d.z.
  const Eigen::Vector3d origin = T_board_camera.translation_mm;
  const double s = b.square_mm;
  auto shade = [&](double px, double py) {
    const auto xu = cam.undistort(cam.from_pixel({px, py}));
    if (!xu) return kGrey;
    const Eigen::Vector3d d = T_board_camera.rotation * Eigen::Vector3d(xu->x(), xu->y(), 1.0);
    const double t = -origin.z() / d.z();
    if (!(t > 0)) return kGrey;
    const Eigen::Vector3d p = origin + t * d;
    const double a = std::floor(p.x() / s), c = std::floor(p.y() / s);
    if (a >= -1 && a < b.inner_cols && c >= -1 && c < b.inner_rows) return (static_cast<long>(a + c) & 1) ? kWhite : kBlack;
    if (a >= -2 && a < b.inner_cols + 1 && c >= -2 && c < b.inner_rows + 1) return kWhite;  // the margin
    return kGrey;
  };
  // Mean over an n x n grid of sample points inside pixel (u, v).
  auto coverage = [&](std::uint32_t u, std::uint32_t v, int n, bool& uniform) {
    double sum = 0, first = -1;
    uniform = true;
    for (int sy = 0; sy < n; ++sy)
      for (int sx = 0; sx < n; ++sx) {
        const double value = shade(u + (sx + 0.5) / n - 0.5, v + (sy + 0.5) / n - 0.5);
        if (first < 0) first = value;
        uniform = uniform && value == first;
        sum += value;
      }
    return sum / (n * n);
  };
  const int fine = 4 * b.supersample;
  for (std::uint32_t v = 0; v < cam.height; ++v)
    for (std::uint32_t u = 0; u < cam.width; ++u) {
      // Adaptive: a pixel whose coarse samples disagree holds an edge and is sampled finely.
      bool uniform = true;
      double value = coverage(u, v, b.supersample, uniform);
      if (!uniform) value = coverage(u, v, fine, uniform);
      const auto g = static_cast<std::uint8_t>(std::lround(value));
      std::uint8_t* p = &rgb[(static_cast<std::size_t>(v) * cam.width + u) * 3];
      p[0] = p[1] = p[2] = g;
    }
}

FramePainter chessboard_painter(ChessboardTarget board, core::CameraModel camera) {
  struct Cache {
    v4l2_pix_format fmt{};
    std::vector<std::uint8_t> rgb, encoded;
    std::size_t used = 0;
  };
  auto cache = std::make_shared<Cache>();
  return [cache, board, camera](std::span<std::uint8_t> image, const v4l2_pix_format& fmt, std::uint32_t,
                                std::int64_t) -> std::size_t {
    Cache& c = *cache;
    if (c.fmt.width != fmt.width || c.fmt.height != fmt.height || c.fmt.pixelformat != fmt.pixelformat) {
      core::CameraModel cam = camera;  // the same lens, scaled to the frame size asked for
      const double sx = static_cast<double>(fmt.width) / camera.width, sy = static_cast<double>(fmt.height) / camera.height;
      cam.width = fmt.width, cam.height = fmt.height;
      cam.fx *= sx, cam.skew *= sx, cam.cx = (camera.cx + 0.5) * sx - 0.5;
      cam.fy *= sy, cam.cy = (camera.cy + 0.5) * sy - 0.5;
      render_chessboard(board, cam, c.rgb);
      c.encoded.resize(fmt.sizeimage);
      c.used = encode_rgb(c.rgb, fmt, c.encoded);
      c.fmt = fmt;
    }
    const std::size_t n = std::min(image.size(), c.used);
    std::copy_n(c.encoded.begin(), n, image.begin());
    return n;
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

ChessboardTarget default_sim_chessboard() {
  ChessboardTarget b;
  // About 300 mm in front, tilted 25 deg about x and 15 deg about y, centred on the axis.
  const Eigen::Quaterniond r = core::quaternion_from_euler_zyx(0.1, 15 * 3.14159265358979 / 180, 25 * 3.14159265358979 / 180);
  const Eigen::Vector3d centre(4 * b.square_mm, 2.5 * b.square_mm, 0);
  b.T_camera_board = {r, Eigen::Vector3d(0, 0, 300) - r * centre};
  return b;
}

}  // namespace lapnav::sim
