// The lens model (core/camera, thesis eq. 4.1-4.5) and the simulated calibration targets: the
// model inverts exactly where it can and refuses where it folds; OpenCV's own corner finder
// locates the rendered board's inner corners where the model puts them (RMS under 0.1 px,
// no bias), rendered directly and after the trip through card, driver and conversion; each
// rendered circle's centroid is the centroid of the circle's exact image, and OpenCV's circle
// grid finder returns the grid in the order of core::calib::pattern_points_mm().
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "lapnav/camera/convert.hpp"
#include "lapnav/camera/v4l2_capture.hpp"
#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/sim/calibration_target.hpp"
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
                           const std::vector<Eigen::Vector2d>& truth, const sim::CalibrationTarget& b) {
  cv::Mat colour(static_cast<int>(h), static_cast<int>(w), CV_8UC3, const_cast<std::uint8_t*>(rgb.data())), grey;
  cv::cvtColor(colour, grey, cv::COLOR_RGB2GRAY);
  std::vector<cv::Point2f> found;
  CornerErrors e;
  if (!cv::findChessboardCorners(grey, {b.pattern.cols, b.pattern.rows}, found)) return e;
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

TEST(LensRays, InterpolatedRaysAreWithinAThousandthOfAPixelOfTheExactInverse) {
  // The pinhole laparoscope and the 155 degree fisheye: at sub-pixel points across the whole
  // image, the angle between the interpolated ray and the exact inverse's, in pixels of focal length.
  for (const core::CameraModel& cam : {sim::default_sim_camera(720, 576), sim::default_sim_fisheye(720, 576)}) {
    const sim::LensRays rays(cam);
    double worst_px = 0;
    int checked = 0;
    for (double py = -0.5; py <= cam.height - 0.5; py += 7.37)
      for (double px = -0.5; px <= cam.width - 0.5; px += 5.13) {
        const auto exact = cam.undistort(cam.from_pixel({px, py}));
        const auto ray = rays.at(px, py);
        ASSERT_EQ(exact.has_value(), ray.has_value()) << px << " " << py;
        if (!exact) continue;
        const double angle =
            std::acos(std::clamp(Eigen::Vector3d(exact->x(), exact->y(), 1).normalized().dot(*ray), -1.0, 1.0));
        worst_px = std::max(worst_px, angle * cam.fx);
        ++checked;
      }
    EXPECT_GT(checked, 10000);
    EXPECT_LT(worst_px, 1e-3) << cam.fx;
    std::printf("%s lens: interpolated rays at most %.1e px from the exact inverse\n",
                cam.distortion == core::DistortionModel::fisheye ? "fisheye" : "pinhole", worst_px);
  }
  core::CameraModel empty = sim::default_sim_camera(720, 576);
  empty.width = empty.height = 0;
  EXPECT_FALSE(sim::LensRays(empty).at(0, 0).has_value());  // no cell to read, and no read outside
}

TEST(ChessboardTarget, CornersAreFoundWhereTheModelPutsThem) {
  const core::CameraModel cam = sim::default_sim_camera(720, 576);
  const sim::CalibrationTarget board = sim::default_sim_chessboard();
  const auto truth = sim::target_points_px(board, cam);
  ASSERT_EQ(truth.size(), 54u);
  for (const auto& t : truth) ASSERT_TRUE(t.x() > 20 && t.x() < 700 && t.y() > 20 && t.y() < 556) << t.transpose();
  std::vector<std::uint8_t> rgb;
  sim::render_target(board, cam, rgb);
  expect_accurate(corner_errors(rgb, 720, 576, truth, board));
}

TEST(ChessboardTarget, ADraftIsThePictureWithAliasedEdges) {
  // A moving target's frame: one sample per pixel. Away from the edges it is the full
  // rendering's picture, and its corners are found within a pixel of the truth (the full
  // rendering's within 0.1 px): enough to see the motion by, for which the guide refuses it.
  const core::CameraModel cam = sim::default_sim_camera(720, 576);
  sim::CalibrationTarget board = sim::default_sim_chessboard();
  std::vector<std::uint8_t> full, draft;
  sim::render_target(board, cam, full);
  board.draft = true;
  sim::render_target(board, cam, draft);
  ASSERT_EQ(full.size(), draft.size());
  std::size_t same = 0;
  for (std::size_t i = 0; i < full.size(); i += 3) same += full[i] == draft[i];
  EXPECT_GT(3.0 * static_cast<double>(same) / static_cast<double>(full.size()), 0.95);
  const CornerErrors e = corner_errors(draft, cam.width, cam.height, sim::target_points_px(board, cam), board);
  EXPECT_LT(e.rms, 0.5);
  EXPECT_LT(e.worst, 1.0);
}

TEST(ChessboardTarget, SurvivesTheCardTheDriverAndTheConversion) {
  sim::LockstepClock clock;
  const core::CameraModel cam = sim::default_sim_camera(720, 576);
  const sim::CalibrationTarget board = sim::default_sim_chessboard();
  sim::SimCaptureCard card(clock, {}, sim::target_painter(board, cam));
  camera::V4l2Capture cap(card, clock, "sim:chessboard");
  ASSERT_TRUE(cap.open().ok());
  ASSERT_TRUE(cap.configure({.fourcc = V4L2_PIX_FMT_YUYV, .width = 720, .height = 576, .fps = 25}).ok());
  auto f = cap.next(200);
  ASSERT_TRUE(f.ok());
  std::vector<std::uint8_t> rgb(720 * 576 * 3);
  ASSERT_TRUE(camera::convert_to_rgb(f.value(), rgb).ok());
  expect_accurate(corner_errors(rgb, 720, 576, sim::target_points_px(board, cam), board));
}

// The centroid of circle c's exact image: its boundary, densely sampled on the target, through
// the camera, as a polygon (the shoelace formula).
Eigen::Vector2d circle_image_centroid(const sim::CalibrationTarget& t, const core::CameraModel& cam,
                                      const Eigen::Vector3d& c) {
  constexpr int kEdge = 4096;
  std::vector<Eigen::Vector2d> poly;
  for (int k = 0; k < kEdge; ++k) {
    const double a = 2 * std::numbers::pi * k / kEdge, r = 0.5 * t.circle_diameter_mm;
    poly.push_back(*cam.project(t.T_camera_target.apply(c + Eigen::Vector3d(r * std::cos(a), r * std::sin(a), 0))));
  }
  double area = 0;
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (int k = 0; k < kEdge; ++k) {
    const Eigen::Vector2d& p = poly[k];
    const Eigen::Vector2d& q = poly[(k + 1) % kEdge];
    const double cross = p.x() * q.y() - q.x() * p.y();
    area += cross;
    m += (p + q) * cross;
  }
  return m / (3 * area);
}

TEST(CircleGridTarget, EachCirclesInkIsCentredOnItsExactImage) {
  const core::CameraModel cam = sim::default_sim_camera(720, 576);
  const sim::CalibrationTarget grid = sim::default_sim_circle_grid();
  std::vector<std::uint8_t> rgb;
  sim::render_target(grid, cam, rgb);
  const auto centres = core::calib::pattern_points_mm(grid.pattern);
  const auto truth = sim::target_points_px(grid, cam);
  ASSERT_EQ(centres.size(), 44u);
  double worst = 0, sum2 = 0, worst_perspective = 0;
  for (std::size_t c = 0; c < centres.size(); ++c) {
    const Eigen::Vector2d exact = circle_image_centroid(grid, cam, centres[c]);
    ASSERT_TRUE(exact.x() > 20 && exact.x() < 700 && exact.y() > 20 && exact.y() < 556) << exact.transpose();
    // Ink (white 220 -> 0, black 30 -> 1) weighted centroid in a window holding only this circle.
    Eigen::Vector2d m = Eigen::Vector2d::Zero();
    double ink = 0;
    for (int v = static_cast<int>(exact.y()) - 14; v <= static_cast<int>(exact.y()) + 14; ++v)
      for (int u = static_cast<int>(exact.x()) - 14; u <= static_cast<int>(exact.x()) + 14; ++u) {
        const double w = (220.0 - rgb[(static_cast<std::size_t>(v) * 720 + static_cast<std::size_t>(u)) * 3]) / 190.0;
        ink += w;
        m += w * Eigen::Vector2d(u, v);
      }
    worst = std::max(worst, (m / ink - exact).norm());
    sum2 += (m / ink - exact).squaredNorm();
    worst_perspective = std::max(worst_perspective, (exact - truth[c]).norm());
  }
  // 8-bit shades and the finite supersampling limit it; a half-pixel convention slip would be 0.5.
  const double rms = std::sqrt(sum2 / static_cast<double>(centres.size()));
  std::printf("ink centroids: %.4f px RMS, worst %.4f px from the exact images\n", rms, worst);
  EXPECT_LT(rms, 0.01);
  EXPECT_LT(worst, 0.02);
  // The image of a circle is not centred on the image of its centre: that offset is real and
  // of the size perspective and distortion give it here.
  EXPECT_GT(worst_perspective, 0.02);
  EXPECT_LT(worst_perspective, 0.5);
}

TEST(CircleGridTarget, OpenCVFindsTheGridInTheTargetsOrder) {
  const core::CameraModel cam = sim::default_sim_camera(720, 576);
  const sim::CalibrationTarget grid = sim::default_sim_circle_grid();
  std::vector<std::uint8_t> rgb;
  sim::render_target(grid, cam, rgb);
  cv::Mat colour(576, 720, CV_8UC3, rgb.data()), grey;
  cv::cvtColor(colour, grey, cv::COLOR_RGB2GRAY);
  std::vector<cv::Point2f> found;
  ASSERT_TRUE(cv::findCirclesGrid(grey, {grid.pattern.cols, grid.pattern.rows}, found, cv::CALIB_CB_ASYMMETRIC_GRID));
  const auto truth = sim::target_points_px(grid, cam);
  const auto centres = core::calib::pattern_points_mm(grid.pattern);
  ASSERT_EQ(found.size(), truth.size());
  double sum2 = 0, sum2_exact = 0;
  for (std::size_t c = 0; c < truth.size(); ++c) {
    const Eigen::Vector2d f(found[c].x, found[c].y);
    ASSERT_LT((f - truth[c]).norm(), 1.0) << "circle " << c << " out of order";
    sum2 += (f - truth[c]).squaredNorm();
    sum2_exact += (f - circle_image_centroid(grid, cam, centres[c])).squaredNorm();
  }
  const double n = static_cast<double>(truth.size());
  std::printf("blob centres: %.3f px RMS from the centres' images, %.3f px from the circles' image centroids\n",
              std::sqrt(sum2 / n), std::sqrt(sum2_exact / n));
  EXPECT_LT(std::sqrt(sum2_exact / n), 0.03);
  EXPECT_LT(std::sqrt(sum2 / n), 0.15);  // 0.07 px here: the perspective bias of blob centroids
}

}  // namespace
}  // namespace lapnav

namespace lapnav::sim {
namespace {

TEST(HandheldTarget, HoldsStillAtEachStationThenMovesWithEveryFeatureInView) {
  const core::CameraModel camera = default_sim_camera(720, 576);
  const CalibrationTarget target = default_sim_chessboard();
  const HandheldMotion motion{.hold_s = 0.5, .move_s = 0.2, .seed = 4};
  const auto in_view = [&](const core::Pose& pose) {
    CalibrationTarget t = target;
    t.T_camera_target = pose;
    for (const auto& px : target_points_px(t, camera))
      if (!(px.x() > 0 && px.y() > 0 && px.x() < 719 && px.y() < 575)) return false;
    return true;
  };
  for (int station = 0; station < 5; ++station) {
    const double t0 = station * 0.7;
    const HandheldPose start = handheld_pose(target, camera, motion, t0 + 0.01),
                       end = handheld_pose(target, camera, motion, t0 + 0.49);
    EXPECT_TRUE(start.still && end.still);
    EXPECT_EQ(start.T_camera_target.translation_mm, end.T_camera_target.translation_mm);
    EXPECT_TRUE(in_view(start.T_camera_target));
    // Half-way through the move: between this station and the next, and not still.
    const HandheldPose moving = handheld_pose(target, camera, motion, t0 + 0.6);
    const HandheldPose next = handheld_pose(target, camera, motion, t0 + 0.71);
    EXPECT_FALSE(moving.still);
    EXPECT_GT((moving.T_camera_target.translation_mm - start.T_camera_target.translation_mm).norm(), 1.0);
    EXPECT_GT((next.T_camera_target.translation_mm - moving.T_camera_target.translation_mm).norm(), 1.0);
    EXPECT_TRUE(in_view(next.T_camera_target));
  }
}

}  // namespace
}  // namespace lapnav::sim
