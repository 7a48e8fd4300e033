// The live-calibration guide: it takes a view only when the pattern is held still
// and the view adds something, says why it did not otherwise, asks for tilt and for the
// emptiest part of the image, and its tilt estimate (before the camera is known) is close to
// the truth.
#include <gtest/gtest.h>

#include <numbers>

#include "lapnav/core/calib/view_guide.hpp"
#include "lapnav/sim/calibration_target.hpp"

namespace lapnav::core::calib {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

// The exact detection of the default chessboard at `pose` through `camera`.
Detection seen(const CameraModel& camera, const Pose& pose, const Pattern& pattern = {}) {
  sim::CalibrationTarget t;
  t.pattern = pattern;
  t.T_camera_target = pose;
  Detection d;
  d.image_px = sim::target_points_px(t, camera);
  for (std::size_t i = 0; i < d.image_px.size(); ++i) d.ids.push_back(static_cast<int>(i));
  return d;
}

// The board's centre `at` (mm, camera frame), tilted `tilt_deg` about the x axis.
Pose board_pose(const Eigen::Vector3d& at, double tilt_deg) {
  const Eigen::Quaterniond r(Eigen::AngleAxisd(tilt_deg * kDeg, Eigen::Vector3d::UnitX()));
  return {r, at - r * Eigen::Vector3d(80, 50, 0)};
}

TEST(ViewGuide, TakesAViewOnlyWhenHeldStillAndNew) {
  CameraModel camera;  // a pinhole: the guide needs no lens
  camera.width = 720, camera.height = 576, camera.fx = camera.fy = 720, camera.cx = 360, camera.cy = 288;
  ViewGuide guide(Pattern{}, 720, 576, {.views = 3});
  auto step = guide.offer("f0", std::nullopt, "no chessboard:9x6:20 chessboard in view");
  EXPECT_EQ(step.verdict, GuideVerdict::no_pattern);
  EXPECT_EQ(step.say, "no pattern: no chessboard:9x6:20 chessboard in view");
  const Detection a = seen(camera, board_pose({-60, -40, 320}, 30));
  EXPECT_EQ(guide.offer("f1", a).verdict, GuideVerdict::moving);  // nothing to compare with yet
  step = guide.offer("f2", a);
  EXPECT_EQ(step.verdict, GuideVerdict::taken);
  EXPECT_EQ(step.say.rfind("view 1 of 3 taken (tilted about 30 deg", 0), 0u) << step.say;
  step = guide.offer("f3", a);
  EXPECT_EQ(step.verdict, GuideVerdict::too_similar);
  // A 2-px shake: not still.
  Detection shaken = a;
  for (auto& p : shaken.image_px) p.x() += 2;
  step = guide.offer("f4", shaken);
  EXPECT_EQ(step.verdict, GuideVerdict::moving);
  EXPECT_EQ(step.say, "hold the pattern still (it moved 2.0 px since the last frame)");
  // Elsewhere in the image, held still: taken.
  const Detection b = seen(camera, board_pose({70, 50, 320}, 30));
  EXPECT_EQ(guide.offer("f5", b).verdict, GuideVerdict::moving);
  EXPECT_EQ(guide.offer("f6", b).verdict, GuideVerdict::taken);
  EXPECT_GT(guide.coverage_fraction(), 0.3);
  // The same place at another tilt is new too.
  const Detection c = seen(camera, board_pose({-60, -40, 320}, -20));
  guide.offer("f7", c);
  EXPECT_EQ(guide.offer("f8", c).verdict, GuideVerdict::taken);
  EXPECT_TRUE(guide.done());
  ASSERT_EQ(guide.views().size(), 3u);
  EXPECT_EQ(guide.views()[1].name, "f6");
  EXPECT_EQ(guide.views()[1].target_mm.size(), 54u);
}

TEST(ViewGuide, AsksForTiltThenForTheEmptiestRegion) {
  CameraModel camera;
  camera.width = 720, camera.height = 576, camera.fx = camera.fy = 720, camera.cx = 360, camera.cy = 288;
  ViewGuide guide(Pattern{}, 720, 576);
  for (const Eigen::Vector3d& at : {Eigen::Vector3d(-90, -70, 320), Eigen::Vector3d(90, -70, 320)}) {
    const Detection face_on = seen(camera, board_pose(at, 5));
    guide.offer("a", face_on);
    ASSERT_EQ(guide.offer("b", face_on).verdict, GuideVerdict::taken);
  }
  EXPECT_EQ(guide.hint(), "tilt the pattern 30 deg or more towards or away from the camera");
  const Detection tilted = seen(camera, board_pose({0, -70, 320}, 35));
  guide.offer("c", tilted);
  ASSERT_EQ(guide.offer("d", tilted).verdict, GuideVerdict::taken);
  // Three views across the top: the bottom is empty.
  EXPECT_EQ(guide.hint().rfind("move the pattern to the bottom", 0), 0u) << guide.hint();
}

TEST(ViewGuide, TiltEstimateBeforeTheCameraIsKnownIsClose) {
  // The guess is a focal length of the larger side; the simulated laparoscope's is 0.9 of it,
  // with barrel distortion.
  const CameraModel camera = sim::default_sim_camera(720, 576);
  for (const double tilt : {0.0, 15.0, 30.0, 45.0}) {
    const Detection d = seen(camera, board_pose({10, 5, 300}, tilt));
    const double estimate = tilt_deg(approximate_normal(d.image_px, pattern_points_mm(Pattern{}), 720, 576));
    EXPECT_NEAR(estimate, tilt, 4.0) << tilt;
  }
  // Fewer than four features determine no homography: taken as face-on, not thrown.
  const std::vector<Eigen::Vector2d> three_px = {{1, 2}, {30, 2}, {1, 40}};
  const std::vector<Eigen::Vector3d> three_mm = {{0, 0, 0}, {20, 0, 0}, {0, 20, 0}};
  EXPECT_EQ(approximate_normal(three_px, three_mm, 720, 576), Eigen::Vector3d::UnitZ());
}

}  // namespace
}  // namespace lapnav::core::calib
