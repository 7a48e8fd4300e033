// The simulated laparoscope's picture (sim/scene_camera.hpp): every liver point it shows lies
// where the lens model projects it (the chain of pinhole render, inverse distortion and
// sampling checked against CameraModel::project), the picture is the liver where it should be,
// and its noise is the noise asked for.
#include "lapnav/sim/scene_camera.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "counted_new.hpp"
#include "gl_fixture.hpp"
#include "lapnav/camera/v4l2_capture.hpp"
#include "lapnav/sim/lockstep_clock.hpp"

namespace lapnav::sim {
namespace {

const LiverPhantom& phantom() {
  static const LiverPhantom p = make_liver_phantom(LiverPhantomOptions::coarse());
  return p;
}

// A PAL laparoscope with strong barrel distortion.
core::CameraModel lens() {
  core::CameraModel c;
  c.width = 192, c.height = 144, c.fx = 160, c.fy = 158, c.cx = 96.3, c.cy = 71.2;
  c.k1 = -0.3, c.k2 = 0.1, c.p1 = 0.001, c.p2 = -0.0005;
  return c;
}

// 90 mm in front of the liver's centre, looking posterior and a little up, rolled.
core::Pose T_camera_ct() {
  const Eigen::Matrix3d look =
      (Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-1.4, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  const core::Pose T_ct_camera{Eigen::Quaterniond(look), phantom().liver_centre_mm + Eigen::Vector3d(5, -130, -15)};
  return T_ct_camera.inverse();
}

class SceneCameraTest : public render::GlTest {};

TEST_F(SceneCameraTest, EveryLiverPointShownLiesWhereTheLensProjectsIt) {
  auto camera = SceneCamera::create(phantom(), lens());
  ASSERT_TRUE(camera) << camera.error().message;
  const core::Pose T = T_camera_ct();
  const auto shown_points = camera.value().render_surface_points(T);
  ASSERT_TRUE(shown_points) << shown_points.error().message;
  const std::vector<float>& points = shown_points.value();
  double worst = 0, sum2 = 0;
  int shown = 0;
  for (std::uint32_t v = 0; v < lens().height; ++v)
    for (std::uint32_t u = 0; u < lens().width; ++u) {
      const float* p = &points[4 * (std::size_t{v} * lens().width + u)];
      if (p[3] != 1.0f) continue;
      const auto projected = lens().project(T.apply(Eigen::Vector3d(p[0], p[1], p[2])));
      ASSERT_TRUE(projected);
      const double e = (*projected - Eigen::Vector2d(u, v)).norm();
      worst = std::max(worst, e);
      sum2 += e * e;
      ++shown;
    }
  std::printf("scene camera: %d liver pixels, reprojection RMS %.4f px, worst %.4f px\n", shown,
              std::sqrt(sum2 / shown), worst);
  EXPECT_GT(shown, 5000);
  EXPECT_LT(worst, 0.1);
}

TEST_F(SceneCameraTest, PictureIsTheLiverOverTheWallWithTheNoiseAsked) {
  SceneCameraOptions o;
  o.noise_sd = 3;
  auto camera = SceneCamera::create(phantom(), lens(), o);
  ASSERT_TRUE(camera);
  const core::Pose T = T_camera_ct();
  const auto shown_points = camera.value().render_surface_points(T);
  ASSERT_TRUE(shown_points) << shown_points.error().message;
  const std::vector<float>& points = shown_points.value();
  const std::vector<std::uint8_t> a = camera.value().render_rgb(T), b = camera.value().render_rgb(T);
  ASSERT_EQ(a.size(), std::size_t{lens().width} * lens().height * 3);
  double liver_red = 0, wall_red = 0, sum = 0, sum2 = 0;
  int liver = 0, wall = 0, n = 0;
  for (std::size_t i = 0; i < a.size() / 3; ++i) {
    const bool on_liver = points[4 * i + 3] == 1.0f;
    (on_liver ? liver_red : wall_red) += a[3 * i];
    (on_liver ? liver : wall) += 1;
    for (std::size_t k = 0; k < 3; ++k) {
      const double d =
          static_cast<double>(a[3 * i + k]) - static_cast<double>(b[3 * i + k]);  // the same picture, other noise
      sum += d, sum2 += d * d, ++n;
    }
  }
  ASSERT_GT(liver, 5000);
  ASSERT_GT(wall, 500);
  EXPECT_GT(liver_red / liver, wall_red / wall + 30);  // lit tissue against the dark wall (51)
  const double sd = std::sqrt(sum2 / n - (sum / n) * (sum / n)) / std::sqrt(2.0);
  EXPECT_NEAR(sd, 3, 0.15);
  o.noise_sd = 0;
  auto clean = SceneCamera::create(phantom(), lens(), o);
  ASSERT_TRUE(clean);
  const std::vector<std::uint8_t> first = clean.value().render_rgb(T);
  EXPECT_EQ(first, clean.value().render_rgb(T));  // no noise: the same picture
  const std::size_t before = testing::new_calls();
  (void)clean.value().render_rgb(T);  // into the camera's own buffers: a frame allocates nothing
  EXPECT_EQ(testing::new_calls() - before, 0u);
  o.noise_sd = -1;
  EXPECT_FALSE(SceneCamera::create(phantom(), lens(), o));
}

TEST_F(SceneCameraTest, TheCaptureCardDeliversThePictureAtEachFramesCaptureTime) {
  // Through the simulated V4L2 card and the V4L2 driver, as the unit will see it: each frame is
  // the scene camera's picture at the pose of that frame's capture time (a camera sliding 1 mm
  // per frame period), the picture a camera of the test's own renders at that time.
  core::CameraModel pal = lens();
  pal.width = 720, pal.height = 576, pal.fx = 600, pal.fy = 593, pal.cx = 361.2, pal.cy = 287.4;
  const core::Pose start = T_camera_ct();
  const auto at = [start](std::int64_t t_ns) {
    core::Pose T = start;
    T.translation_mm.x() += static_cast<double>(t_ns) / 40e6;  // 1 mm per 40 ms
    return T;
  };
  SceneCameraOptions clean;
  clean.noise_sd = 0;
  auto reference = SceneCamera::create(phantom(), pal, clean);  // in the test's context
  ASSERT_TRUE(reference);
  SceneCameraFeed feed = scene_camera_feed(phantom(), pal, at, clean);
  LockstepClock clock;
  SimCaptureConfig config;
  config.formats = {V4L2_PIX_FMT_RGB24};
  SimCaptureCard card(clock, config, feed.painter);
  camera::V4l2Capture capture(card, clock, "sim");
  ASSERT_TRUE(capture.open().ok());
  ASSERT_TRUE(capture.configure({.fourcc = V4L2_PIX_FMT_RGB24, .width = 720, .height = 576, .fps = 25}).ok());
  for (int i = 0; i < 3; ++i) {
    auto f = capture.next(2000);
    ASSERT_TRUE(f.ok()) << f.error().message << " " << *feed.error;
    const camera::Frame& frame = f.value();
    const std::vector<std::uint8_t> captured(frame.data.begin(), frame.data.end());
    ASSERT_TRUE(capture.release(frame).ok());
    ASSERT_TRUE(context_->make_current());  // the painter's context was current for the frame
    const std::vector<std::uint8_t> expected = reference.value().render_rgb(at(frame.t_capture_ns));
    ASSERT_EQ(captured.size(), expected.size());
    std::size_t differing = 0;
    int worst = 0;
    for (std::size_t k = 0; k < captured.size(); ++k) {
      const int d = std::abs(int{captured[k]} - int{expected[k]});
      differing += d != 0;
      worst = std::max(worst, d);
    }
    // V4L2 stamps are whole microseconds; the painter drew at the card's nanosecond: a pose a
    // few nanometres apart, so a few edge pixels one level off (at the frame's due time instead,
    // 0.26 ms earlier, 10,000 to 20,000 bytes differ, by up to 15).
    EXPECT_LE(worst, 1) << "frame " << i;
    EXPECT_LT(differing, captured.size() / 10000) << "frame " << i;
  }
  EXPECT_EQ(*feed.error, "");
}

TEST_F(SceneCameraTest, AFeedOfTheWrongSizeSaysSo) {
  SceneCameraFeed feed = scene_camera_feed(phantom(), lens(), [](std::int64_t) { return T_camera_ct(); });
  v4l2_pix_format fmt{};
  fmt.width = 720, fmt.height = 576, fmt.pixelformat = V4L2_PIX_FMT_RGB24, fmt.bytesperline = 720 * 3,
  fmt.sizeimage = 720 * 576 * 3;
  std::vector<std::uint8_t> image(fmt.sizeimage, 7);
  feed.painter(image, fmt, 0, 0);
  EXPECT_EQ(*feed.error, "scene camera: the card sends 720x576, the lens is 192x144");
  EXPECT_EQ(std::count(image.begin(), image.end(), 0), static_cast<std::ptrdiff_t>(image.size()));  // black
}

}  // namespace
}  // namespace lapnav::sim
