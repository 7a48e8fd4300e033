// Hand-eye refinement on reprojection error: with the features as detected (pixel
// noise) instead of solvePnP's camera poses, the maximum-likelihood fit recovers X more
// accurately than the closure refinement on the same stations, its reported uncertainty
// matches its spread over trials, and bad input is refused.
#include <gtest/gtest.h>

#include <numbers>

#include "lapnav/core/calib/hand_eye_images.hpp"
#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/sim/calibration_scenes.hpp"
#include "lapnav/sim/calibration_target.hpp"

namespace lapnav::core::calib {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

TEST(HandEyeImages, MoreAccurateThanTheClosuresAndItsUncertaintyIsHonest) {
  const sim::HandEyeWorld world;
  const CameraModel lens = sim::default_sim_camera(720, 576);
  // An optical tracker's noise, where the camera poses' depth error matters most.
  const HandEyeNoise tracker{.tracker_mm = 0.1, .tracker_deg = 0.05};
  constexpr int kTrials = 12;
  double closure_deg = 0, closure_mm = 0, image_deg = 0, image_mm = 0, normalised2 = 0;
  for (int t = 0; t < kTrials; ++t) {
    const auto scene =
        sim::simulated_hand_eye_images(world, lens, Pattern{}, 12, 0.2, tracker, 50 + static_cast<unsigned>(t));
    auto closures = calibrate_hand_eye(scene.poses, {.noise = tracker, .bootstrap = 0});
    ASSERT_TRUE(closures.ok()) << closures.error().message;
    auto images =
        refine_hand_eye_on_images(scene.images, lens, closures.value().T_sensor_camera, closures.value().T_field_target,
                                  {.pixel_sd = 0.2, .tracker_mm = 0.1, .tracker_deg = 0.05});
    ASSERT_TRUE(images.ok()) << images.error().message;
    const auto& r = images.value();
    EXPECT_LT(r.reprojection_rms_px, 0.2 * std::numbers::sqrt2 * 1.15);
    closure_deg += angle_between(closures.value().T_sensor_camera.rotation, world.T_sensor_camera.rotation) / kDeg;
    closure_mm += (closures.value().T_sensor_camera.translation_mm - world.T_sensor_camera.translation_mm).norm();
    image_deg += angle_between(r.T_sensor_camera.rotation, world.T_sensor_camera.rotation) / kDeg;
    const Eigen::Vector3d e = r.T_sensor_camera.translation_mm - world.T_sensor_camera.translation_mm;
    image_mm += e.norm();
    normalised2 += e.cwiseQuotient(r.translation_sd_mm).squaredNorm() / 3;
  }
  std::printf("mean error of X: closures %.3f deg %.2f mm, images %.3f deg %.2f mm; translation error / sd RMS %.2f\n",
              closure_deg / kTrials, closure_mm / kTrials, image_deg / kTrials, image_mm / kTrials,
              std::sqrt(normalised2 / kTrials));
  // Here 0.44 against 0.59 mm and 0.118 against 0.134 deg.
  EXPECT_LT(image_mm, 0.9 * closure_mm);
  EXPECT_LT(image_deg, closure_deg);
  EXPECT_GT(std::sqrt(normalised2 / kTrials), 0.6);
  EXPECT_LT(std::sqrt(normalised2 / kTrials), 1.6);
}

TEST(HandEyeImages, BadInputIsRefused) {
  const CameraModel lens = sim::default_sim_camera(720, 576);
  const auto scene = sim::simulated_hand_eye_images(sim::HandEyeWorld{}, lens, Pattern{}, 4, 0.2, {}, 3);
  const Pose x, y;
  auto few = refine_hand_eye_on_images({scene.images.begin(), scene.images.begin() + 2}, lens, x, y);
  ASSERT_FALSE(few.ok());
  EXPECT_EQ(few.error().message, "the image refinement needs 3 or more stations");
  auto zero = refine_hand_eye_on_images(scene.images, lens, x, y, {.pixel_sd = 0});
  ASSERT_FALSE(zero.ok());
  EXPECT_EQ(zero.error().message, "the image refinement's noise model needs positive, finite standard deviations");
  auto stations = scene.images;
  stations[1].target_mm.pop_back();
  auto mismatched = refine_hand_eye_on_images(stations, lens, x, y);
  ASSERT_FALSE(mismatched.ok());
  EXPECT_EQ(mismatched.error().message, "each station needs 4 or more features, each with its target point");
}

}  // namespace
}  // namespace lapnav::core::calib
