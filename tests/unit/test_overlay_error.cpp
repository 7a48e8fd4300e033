// The overlay error of thesis eq. 4.17: zero for a marker seen where it projects, the
// perpendicular offset for one moved across the ray, nothing for one moved along it, the
// distance to the camera for one behind it; refused where the lens has no inverse. And the
// chain of eq. 4.16 that places the CT in the camera.
#include <gtest/gtest.h>

#include "lapnav/core/registration/overlay_chain.hpp"
#include "lapnav/core/registration/overlay_error.hpp"

namespace lapnav::core::registration {
namespace {

CameraModel pal_lens() {
  CameraModel c;
  c.width = 720, c.height = 576, c.fx = c.fy = 648, c.cx = 362.7, c.cy = 285.4;
  c.k1 = -0.25, c.k2 = 0.08, c.p1 = 0.001, c.p2 = -0.0005;
  return c;
}

const Pose kCameraFromCt{Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 1, -0.3).normalized())),
                         Eigen::Vector3d(40, -25, 180)};

TEST(OverlayError, IsTheDistanceFromThePointToTheBackProjectedRay) {
  const CameraModel lens = pal_lens();
  const Eigen::Vector3d p_ct(-12, 30, 55);
  const Eigen::Vector3d p_cam = kCameraFromCt.apply(p_ct);
  const Eigen::Vector2d seen = *lens.project(p_cam);
  auto exact = overlay_error(lens, kCameraFromCt, seen, p_ct);
  ASSERT_TRUE(exact.ok()) << exact.error().message;
  EXPECT_LT(exact.value().distance_mm, 1e-9);
  EXPECT_LT((exact.value().closest_ct_mm - p_ct).norm(), 1e-9);
  // Moved 2.5 mm across the ray (in the camera's frame), then 40 mm along it.
  const Eigen::Vector3d ray = p_cam.normalized();
  const Eigen::Vector3d across = ray.unitOrthogonal();
  const Pose T_ct_camera = kCameraFromCt.inverse();
  auto moved = overlay_error(lens, kCameraFromCt, seen, T_ct_camera.apply(p_cam + 2.5 * across));
  ASSERT_TRUE(moved.ok());
  EXPECT_NEAR(moved.value().distance_mm, 2.5, 1e-9);
  auto along = overlay_error(lens, kCameraFromCt, seen, T_ct_camera.apply(p_cam + 40 * ray));
  ASSERT_TRUE(along.ok());
  EXPECT_LT(along.value().distance_mm, 1e-9);
  // Behind the camera: the distance to its centre.
  auto behind = overlay_error(lens, kCameraFromCt, seen, T_ct_camera.apply(-30 * ray));
  ASSERT_TRUE(behind.ok());
  EXPECT_NEAR(behind.value().distance_mm, 30, 1e-9);
}

TEST(OverlayError, RefusesPixelsWithoutAnInverseAndNonFiniteInput) {
  CameraModel folding = pal_lens();
  folding.k1 = -0.6, folding.k2 = 0;  // folds at r = 0.5; the image's corner is beyond
  auto corner = overlay_error(folding, kCameraFromCt, {0, 0}, {0, 0, 0});
  ASSERT_FALSE(corner.ok());
  EXPECT_EQ(corner.error().message, "the lens has no inverse at this pixel: it lies where the model folds over");
  EXPECT_FALSE(overlay_error(pal_lens(), kCameraFromCt, {NAN, 3}, {0, 0, 0}).ok());
}

}  // namespace
}  // namespace lapnav::core::registration

namespace lapnav::core {
namespace {

// Eq. 4.16 against the physical chain: a CT point carried into the field by the registration,
// then into the camera by the field's view of the camera (the sensor, then the hand-eye offset).
TEST(OverlayChain, CarriesCtPointsIntoTheCameraAsThePhysicalChainDoes) {
  const Pose T_field_sensor{Eigen::Quaterniond(Eigen::AngleAxisd(2.9, Eigen::Vector3d(1, -0.4, 0.2).normalized())),
                            Eigen::Vector3d(-120, 85, -310)};
  const Pose T_sensor_camera{Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0, 1, 1).normalized())),
                             Eigen::Vector3d(4, -2, 35)};
  const Pose T_field_ct{Eigen::Quaterniond(Eigen::AngleAxisd(-1.2, Eigen::Vector3d(0.3, 0.1, 1).normalized())),
                        Eigen::Vector3d(-250, 40, -900)};
  const Pose T_camera_ct = camera_from_ct(T_field_sensor, T_sensor_camera, T_field_ct);
  for (const Eigen::Vector3d& p_ct :
       {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(120, -80, 45), Eigen::Vector3d(-3e3, 2e3, 1e3)}) {
    const Eigen::Vector3d p_field = T_field_ct.rotation * p_ct + T_field_ct.translation_mm;
    const Eigen::Vector3d p_sensor = T_field_sensor.rotation.conjugate() * (p_field - T_field_sensor.translation_mm);
    const Eigen::Vector3d p_camera = T_sensor_camera.rotation.conjugate() * (p_sensor - T_sensor_camera.translation_mm);
    EXPECT_LT((T_camera_ct.apply(p_ct) - p_camera).norm(), 1e-9 * (1 + p_ct.norm()));
  }
}

}  // namespace
}  // namespace lapnav::core
