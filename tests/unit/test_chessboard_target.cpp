// The lens model (core/camera, thesis eq. 4.1-4.5) and the simulated chessboard target: the
// model inverts exactly where it can and refuses where it folds; OpenCV's own corner finder
// locates the rendered board's inner corners where the model puts them (RMS under 0.1 px,
// no bias), rendered directly and after the trip through card, driver and conversion.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "lapnav/camera/convert.hpp"
#include "lapnav/camera/v4l2_capture.hpp"
#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/sim/chessboard_target.hpp"
#include "lapnav/sim/lockstep_clock.hpp"

namespace lapnav {
namespace {

TEST(CameraModel, UndistortInvertsDistortAcrossTheField) {
  const core::CameraModel cam = sim::default_sim_camera(720, 576);
  double worst = 0;
  for (double x = -0.55; x <= 0.55; x += 0.05)
    for (double y = -0.45; y <= 0.45; y += 0.05) {
      const Eigen::Vector2d u(x, y);
      const auto back = cam.undistort(cam.distort(u));
      ASSERT_TRUE(back.has_value()) << x << " " << y;
      worst = std::max(worst, (*back - u).norm());
    }
  EXPECT_LT(worst, 1e-12);
  // Pixels round-trip through (4.5) with skew too.
  core::CameraModel skewed = cam;
  skewed.skew = 1.5;
  const Eigen::Vector2d px(100.25, 400.75);
  EXPECT_LT((skewed.to_pixel(skewed.from_pixel(px)) - px).norm(), 1e-12);
  EXPECT_FALSE(cam.project({0, 0, -1}).has_value());
  // Project agrees with the equations written out for one point.
  const auto p = cam.project({30, -20, 300});
  const double xu = 0.1, yu = -20.0 / 300, r2 = xu * xu + yu * yu, radial = 1 + cam.k1 * r2 + cam.k2 * r2 * r2;
  const double xd = radial * xu + 2 * cam.p1 * xu * yu + cam.p2 * (r2 + 2 * xu * xu);
  const double yd = radial * yu + cam.p1 * (r2 + 2 * yu * yu) + 2 * cam.p2 * xu * yu;
  EXPECT_NEAR(p->x(), cam.fx * xd + cam.cx, 1e-9);
  EXPECT_NEAR(p->y(), cam.fy * yd + cam.cy, 1e-9);
}

TEST(CameraModel, RefusesToInvertBeyondTheFold) {
  core::CameraModel strong;
  strong.k1 = -1.0;  // (1 - r^2) r peaks at r = 1/sqrt(3): nothing distorts beyond 0.385
  EXPECT_TRUE(strong.undistort({0.3, 0.0}).has_value());
  EXPECT_FALSE(strong.undistort({0.5, 0.0}).has_value());
}

// Detected inner corners against the truth, matched nearest to nearest: RMS, worst, and the
// mean offset (a bias in the rendering or in the pixel convention would show there).
struct CornerErrors {
  double rms = INFINITY, worst = INFINITY, bias = INFINITY;
};

CornerErrors corner_errors(const std::vector<std::uint8_t>& rgb, std::uint32_t w, std::uint32_t h,
                           const std::vector<Eigen::Vector2d>& truth, const sim::ChessboardTarget& b) {
  cv::Mat colour(static_cast<int>(h), static_cast<int>(w), CV_8UC3, const_cast<std::uint8_t*>(rgb.data())), grey;
  cv::cvtColor(colour, grey, cv::COLOR_RGB2GRAY);
  std::vector<cv::Point2f> found;
  CornerErrors e;
  if (!cv::findChessboardCorners(grey, {b.inner_cols, b.inner_rows}, found)) return e;
  cv::cornerSubPix(grey, found, {5, 5}, {-1, -1}, {cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4});
  double sum2 = 0;
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();
  e.worst = 0;
  for (const auto& t : truth) {
    Eigen::Vector2d best = Eigen::Vector2d::Constant(INFINITY);
    for (const auto& f : found)
      if ((Eigen::Vector2d(f.x, f.y) - t).norm() < best.norm()) best = Eigen::Vector2d(f.x, f.y) - t;
    e.worst = std::max(e.worst, best.norm());
    sum2 += best.squaredNorm();
    offset += best;
  }
  e.rms = std::sqrt(sum2 / static_cast<double>(truth.size()));
  e.bias = (offset / static_cast<double>(truth.size())).norm();
  return e;
}

// OpenCV's detector is the judge, and it has its own error on a single corner (0.1-0.15 px
// here at its best window); the rendering's own error shows in the RMS and the bias.
void expect_accurate(const CornerErrors& e) {
  EXPECT_LT(e.rms, 0.1);
  EXPECT_LT(e.bias, 0.02);
  EXPECT_LT(e.worst, 0.2);
}

TEST(ChessboardTarget, CornersAreFoundWhereTheModelPutsThem) {
  const core::CameraModel cam = sim::default_sim_camera(720, 576);
  const sim::ChessboardTarget board = sim::default_sim_chessboard();
  const auto truth = sim::chessboard_corners_px(board, cam);
  ASSERT_EQ(truth.size(), 54u);
  for (const auto& t : truth) ASSERT_TRUE(t.x() > 20 && t.x() < 700 && t.y() > 20 && t.y() < 556) << t.transpose();
  std::vector<std::uint8_t> rgb;
  sim::render_chessboard(board, cam, rgb);
  expect_accurate(corner_errors(rgb, 720, 576, truth, board));
}

TEST(ChessboardTarget, SurvivesTheCardTheDriverAndTheConversion) {
  sim::LockstepClock clock;
  const core::CameraModel cam = sim::default_sim_camera(720, 576);
  const sim::ChessboardTarget board = sim::default_sim_chessboard();
  sim::SimCaptureCard card(clock, {}, sim::chessboard_painter(board, cam));
  camera::V4l2Capture cap(card, clock, "sim:chessboard");
  ASSERT_TRUE(cap.open().ok());
  ASSERT_TRUE(cap.configure({.fourcc = V4L2_PIX_FMT_YUYV, .width = 720, .height = 576, .fps = 25}).ok());
  auto f = cap.next(200);
  ASSERT_TRUE(f.ok());
  std::vector<std::uint8_t> rgb(720 * 576 * 3);
  ASSERT_TRUE(camera::convert_to_rgb(f.value(), rgb).ok());
  expect_accurate(corner_errors(rgb, 720, 576, sim::chessboard_corners_px(board, cam), board));
}

}  // namespace
}  // namespace lapnav
