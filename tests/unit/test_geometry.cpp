// Property tests of core/geometry: round trips, inverses and composition over random poses,
// with the extreme cases docs/testing.md lists (angle 0 and 180 deg, gimbal lock, 1e4 mm).
#include <gtest/gtest.h>

#include <numbers>
#include <random>
#include <vector>

#include "lapnav/core/geometry/frame_graph.hpp"
#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::core {
namespace {

constexpr double kPi = std::numbers::pi;

// Random rotations, plus the hard ones: identity, tiny, exactly and almost 180 deg.
std::vector<Eigen::Quaterniond> test_rotations() {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0, 1);
  std::vector<Eigen::Quaterniond> out;
  for (int i = 0; i < 200; ++i) out.push_back(Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized());
  const Eigen::Vector3d axis = Eigen::Vector3d(1, -2, 0.5).normalized();
  for (double angle : {0.0, 1e-12, 1e-7, 1e-3, kPi - 1e-9, kPi, kPi - 1e-4})
    out.push_back(Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis)));
  out.push_back(Eigen::Quaterniond(0, 1, 0, 0));  // half turn, w exactly 0
  return out;
}

Pose random_pose(std::mt19937& rng, double scale_mm) {
  std::normal_distribution<double> n(0, 1);
  return {Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized(),
          scale_mm * Eigen::Vector3d(n(rng), n(rng), n(rng))};
}

TEST(Rotation, ExpLogRoundTripIncludingZeroAndHalfTurn) {
  for (const auto& q : test_rotations()) {
    const Eigen::Vector3d phi = so3_log(q);
    ASSERT_TRUE(phi.allFinite());
    EXPECT_LE(phi.norm(), kPi + 1e-12);
    EXPECT_LT(angle_between(so3_exp(phi), q), 1e-9) << q.coeffs().transpose();
    EXPECT_NEAR(so3_exp(phi).norm(), 1.0, 1e-15);
  }
  // log(exp(phi)) == phi for |phi| < pi, including the Taylor branch.
  for (double a : {0.0, 1e-14, 1e-9, 1e-8, 2e-8, 0.1, 3.0}) {
    const Eigen::Vector3d phi = a * Eigen::Vector3d(0.6, 0.0, -0.8);
    EXPECT_LT((so3_log(so3_exp(phi)) - phi).norm(), 1e-12 * std::max(1.0, a)) << a;
  }
}

TEST(Rotation, AngleBetweenIsExactNearZeroAndHalfTurn) {
  const Eigen::Vector3d axis = Eigen::Vector3d::UnitY();
  for (double a : {1e-10, 1e-6, 0.5, kPi - 1e-6, kPi}) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(a, axis));
    EXPECT_NEAR(angle_between(Eigen::Quaterniond::Identity(), q), a, 1e-12 * std::max(1.0, a)) << a;
    EXPECT_NEAR(angle_between(q, Eigen::Quaterniond(-q.coeffs())), 0.0, 1e-12);  // q and -q: same rotation
  }
}

TEST(Rotation, SlerpEndpointsMidpointAndShortArc) {
  const auto rs = test_rotations();
  for (std::size_t i = 0; i + 1 < rs.size(); ++i) {
    const auto &a = rs[i], &b = rs[i + 1];
    EXPECT_LT(angle_between(slerp(a, b, 0), a), 1e-9);
    EXPECT_LT(angle_between(slerp(a, b, 1), b), 1e-9);
    const double total = angle_between(a, b);
    const Eigen::Quaterniond m = slerp(a, b, 0.25);
    EXPECT_NEAR(angle_between(a, m), 0.25 * total, 1e-9);
    EXPECT_NEAR(angle_between(m, b), 0.75 * total, 1e-9);
  }
  // -q is the same rotation: slerp must take the short way, not swing round.
  const Eigen::Quaterniond a(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()));
  const Eigen::Quaterniond b(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  EXPECT_NEAR(angle_between(a, slerp(a, Eigen::Quaterniond(-b.coeffs()), 0.5)), 0.1, 1e-12);
}

TEST(Rotation, EulerZyxRoundTripAndGimbalLock) {
  for (double az : {-3.0, -1.0, 0.0, 0.7, 3.1})
    for (double el : {-kPi / 2, -kPi / 2 + 1e-9, -0.4, 0.0, 1.2, kPi / 2 - 1e-7, kPi / 2})
      for (double roll : {-2.5, 0.0, 0.3}) {
        const Eigen::Quaterniond q = quaternion_from_euler_zyx(az, el, roll);
        EXPECT_NEAR(q.norm(), 1.0, 1e-15);
        // Matches the matrix product Rz Ry Rx.
        const Eigen::Matrix3d r =
            (Eigen::AngleAxisd(az, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(el, Eigen::Vector3d::UnitY()) *
             Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                .toRotationMatrix();
        EXPECT_LT((q.toRotationMatrix() - r).cwiseAbs().maxCoeff(), 1e-14);
        // The angles that come back describe the same rotation, even where they are not unique.
        const Eigen::Vector3d a = euler_zyx_from_quaternion(q);
        ASSERT_TRUE(a.allFinite());
        EXPECT_LT(angle_between(quaternion_from_euler_zyx(a[0], a[1], a[2]), q), 2e-6)
            << az << " " << el << " " << roll;
      }
}

TEST(Rotation, AverageRecoversTheMeanAndIsSignBlind) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 0.05);
  const Eigen::Quaterniond centre = quaternion_from_euler_zyx(0.4, -1.1, 2.9);
  std::vector<Eigen::Quaterniond> qs;
  for (int i = 0; i < 2000; ++i) {
    Eigen::Quaterniond q = centre * so3_exp({n(rng), n(rng), n(rng)});
    if (i % 2) q.coeffs() = -q.coeffs();  // half of them on the other hemisphere
    qs.push_back(q);
  }
  const auto avg = average_rotation(qs);
  ASSERT_TRUE(avg.ok());
  // 2000 samples of 0.05 rad noise per axis: the mean is good to ~0.05 / sqrt(2000) per axis.
  EXPECT_LT(angle_between(avg.value(), centre), 0.005);
  // Weights: one rotation with all the weight wins.
  const std::vector<double> w{1e-9, 1.0};
  const std::vector<Eigen::Quaterniond> two{centre, Eigen::Quaterniond::Identity()};
  EXPECT_LT(angle_between(average_rotation(two, w).value(), Eigen::Quaterniond::Identity()), 1e-4);
}

TEST(Rotation, AverageRefusesWhatHasNoAnswer) {
  EXPECT_FALSE(average_rotation({}).ok());
  const std::vector<Eigen::Quaterniond> opposite{Eigen::Quaterniond::Identity(), Eigen::Quaterniond(0, 1, 0, 0)};
  const auto r = average_rotation(opposite);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("not unique"), std::string::npos);
  const std::vector<double> bad{1.0, -1.0};
  EXPECT_FALSE(average_rotation(opposite, bad).ok());
  const std::vector<Eigen::Quaterniond> nan{Eigen::Quaterniond(NAN, 0, 0, 0)};
  EXPECT_FALSE(average_rotation(nan).ok());
}

TEST(Rotation, NearestRotationProjectsAPerturbedMatrix) {
  const Eigen::Matrix3d r = quaternion_from_euler_zyx(1, 0.5, -0.2).toRotationMatrix();
  Eigen::Matrix3d m = r;
  m(0, 1) += 0.02;
  m(2, 2) *= 1.03;
  const Eigen::Matrix3d p = nearest_rotation(m);
  EXPECT_LT((p.transpose() * p - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-13);
  EXPECT_NEAR(p.determinant(), 1.0, 1e-13);
  EXPECT_LT((p - r).norm(), 0.04);
}

TEST(Rotation, SwingAboutZHasNoTwistAndKeepsTheAxis) {
  for (const auto& q : test_rotations()) {
    const Eigen::Quaterniond s = swing_about(q, Eigen::Vector3d::UnitZ());
    EXPECT_NEAR(s.z(), 0.0, 1e-12);
    EXPECT_NEAR(s.norm(), 1.0, 1e-12);
    // The swing points the coil axis where q does (the one thing a 5-DOF sensor measures).
    EXPECT_LT(((s * Eigen::Vector3d::UnitZ()) - (q * Eigen::Vector3d::UnitZ())).norm(), 1e-9);
  }
}

TEST(Pose, InverseCompositionAndMatrixRoundTrip) {
  std::mt19937 rng(11);
  for (double scale : {1.0, 300.0, 1e4}) {
    for (int i = 0; i < 300; ++i) {
      const Pose a = random_pose(rng, scale), b = random_pose(rng, scale), c = random_pose(rng, scale);
      const double tol = 1e-12 * scale * 10;
      EXPECT_LT(translation_distance_mm(a * a.inverse(), Pose::identity()), tol);
      EXPECT_LT(rotation_distance_rad(a.inverse() * a, Pose::identity()), 1e-12);
      // Associativity and the composed action on a point.
      EXPECT_LT(translation_distance_mm((a * b) * c, a * (b * c)), tol);
      const Eigen::Vector3d p = scale * Eigen::Vector3d(0.3, -0.2, 0.9);
      EXPECT_LT(((a * b).apply(p) - a.apply(b.apply(p))).norm(), tol);
      // (ab)^-1 = b^-1 a^-1
      EXPECT_LT(translation_distance_mm((a * b).inverse(), b.inverse() * a.inverse()), tol);
      // Matrix round trip and agreement with the 4x4 product.
      const auto back = pose_from_matrix(a.matrix());
      ASSERT_TRUE(back.ok());
      EXPECT_LT(translation_distance_mm(back.value(), a), tol);
      EXPECT_LT(rotation_distance_rad(back.value(), a), 1e-12);
      EXPECT_LT(((a * b).matrix() - a.matrix() * b.matrix()).cwiseAbs().maxCoeff(), tol);
    }
  }
}

TEST(Pose, LongChainsStayRigid) {
  std::mt19937 rng(5);
  Pose chain;
  for (int i = 0; i < 100000; ++i) chain = chain * random_pose(rng, 10.0);
  EXPECT_NEAR(chain.rotation.norm(), 1.0, 1e-12);
}

TEST(Pose, FromMatrixRefusesWhatIsNotRigid) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 0) = -1;  // reflection
  EXPECT_NE(pose_from_matrix(m).error().message.find("reflection"), std::string::npos);
  m = 1.1 * Eigen::Matrix4d::Identity();
  m(3, 3) = 1;  // scaled
  EXPECT_NE(pose_from_matrix(m).error().message.find("not orthonormal"), std::string::npos);
  m = Eigen::Matrix4d::Identity();
  m(3, 0) = 0.5;
  EXPECT_NE(pose_from_matrix(m).error().message.find("last row"), std::string::npos);
  m = Eigen::Matrix4d::Identity();
  m(1, 3) = NAN;
  EXPECT_FALSE(pose_from_matrix(m).ok());
  // A PLUS-style matrix printed to 6 digits is accepted and made exactly orthonormal.
  m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() << 0.97524, 0.15126, 0.161332, -0.16592, 0.98276, 0.0815699, -0.146213, -0.106318, 0.983523;
  const auto p = pose_from_matrix(m);
  ASSERT_TRUE(p.ok());
  EXPECT_NEAR(p.value().rotation.norm(), 1.0, 1e-15);
}

TEST(FrameGraph, ComposesThesisChainAndReportsOldestEdge) {
  // Eq. 4.16: T_camera_ct = inv(T_sensor_camera) * inv(T_field_sensor) * T_field_ct.
  std::mt19937 rng(2);
  const Pose T_field_sensor = random_pose(rng, 200), T_sensor_camera = random_pose(rng, 20),
             T_field_ct = random_pose(rng, 300);
  FrameGraph g;
  const FrameId field = g.frame("field").value(), sensor = g.frame("sensor").value(),
                camera = g.frame("camera").value(), ct = g.frame("ct").value();
  ASSERT_TRUE(g.set(field, sensor, T_field_sensor, 5'000, "aurora:0A").ok());
  ASSERT_TRUE(g.set_static(sensor, camera, T_sensor_camera, "handeye.yaml").ok());
  ASSERT_TRUE(g.set(field, ct, T_field_ct, 1'000, "registration").ok());
  const auto r = g.lookup(camera, ct);
  ASSERT_TRUE(r.ok());
  const Pose expected = T_sensor_camera.inverse() * T_field_sensor.inverse() * T_field_ct;
  EXPECT_LT(translation_distance_mm(r.value().transform, expected), 1e-9);
  EXPECT_LT(rotation_distance_rad(r.value().transform, expected), 1e-12);
  EXPECT_EQ(r.value().edges, 3);
  EXPECT_EQ(r.value().oldest_stamp_ns, 1'000);
  EXPECT_EQ(r.value().oldest_source, "registration");
  // The reverse lookup is the inverse.
  EXPECT_LT(translation_distance_mm(g.lookup(ct, camera).value().transform, expected.inverse()), 1e-9);
  // Updating an edge (given the other way round) replaces it and its stamp.
  ASSERT_TRUE(g.set(ct, field, T_field_ct.inverse(), 9'000, "registration").ok());
  EXPECT_EQ(g.lookup(camera, ct).value().oldest_stamp_ns, 5'000);
  EXPECT_EQ(g.lookup(camera, ct).value().oldest_source, "aurora:0A");
}

TEST(FrameGraph, RefusesLoopsUnknownPathsAndNonFinitePoses) {
  FrameGraph g;
  const FrameId a = g.frame("a").value(), b = g.frame("b").value(), c = g.frame("c").value();
  const FrameId d = g.frame("d").value();
  ASSERT_TRUE(g.set_static(a, b, Pose{}, "x").ok());
  ASSERT_TRUE(g.set_static(b, c, Pose{}, "y").ok());
  const auto loop = g.set_static(a, c, Pose{}, "z");
  ASSERT_FALSE(loop.ok());
  EXPECT_NE(loop.error().message.find("already connected"), std::string::npos);
  const auto none = g.lookup(a, d);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().message.find("no transform known between d and a"), std::string::npos);
  Pose nan;
  nan.translation_mm.x() = NAN;
  EXPECT_FALSE(g.set(c, d, nan, 1, "tracker").ok());
  EXPECT_FALSE(g.lookup(a, d).ok());  // the bad edge did not go in
  EXPECT_EQ(g.lookup(a, a).value().edges, 0);
}

}  // namespace
}  // namespace lapnav::core
