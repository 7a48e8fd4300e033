// Bird codec against the published examples (docs/protocols.md §3.5), round trips of every
// record format within the 14-bit quantisation, gimbal lock, and phasing resynchronisation.
#include <gtest/gtest.h>

#include <numbers>
#include <random>
#include <vector>

#include <Eigen/SVD>

#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/emtracker/bird_codec.hpp"

namespace bird = lapnav::emtracker::bird;
using bird::RecordFormat;

namespace {
constexpr double kFs36 = bird::full_scale_mm(false);
constexpr double kDeg = std::numbers::pi / 180.0;

double rotation_distance(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) { return a.angularDistance(b); }
}  // namespace

TEST(BirdWord, LaserBirdWorkedExample) {  // LASERBIRD p.45
  const std::uint8_t bytes[] = {0xC8, 0x08, 0x51, 0x19, 0x59, 0x2A};
  EXPECT_EQ(static_cast<std::uint16_t>(bird::decode_word(bytes[0], bytes[1])), 0x1120);
  EXPECT_EQ(static_cast<std::uint16_t>(bird::decode_word(bytes[2], bytes[3])), 0x3344);
  EXPECT_EQ(static_cast<std::uint16_t>(bird::decode_word(bytes[4], bytes[5])), 0x5564);
  std::uint8_t enc[2];
  bird::encode_word(0x1120, true, enc);
  EXPECT_EQ(enc[0], 0xC8);
  EXPECT_EQ(enc[1], 0x08);
}

TEST(BirdRecord, SynthesizedPositionQuaternion) {  // docs/protocols.md §3.5
  const std::vector<std::uint8_t> rec{0x80, 0x20, 0x00, 0x70, 0x00, 0x00, 0x20,
                                      0x2D, 0x00, 0x00, 0x00, 0x00, 0x20, 0x2D};
  bird::BirdRecord out;
  ASSERT_EQ(bird::decode_record(rec, {RecordFormat::position_quaternion}, kFs36, out), bird::RecordError::ok);
  EXPECT_NEAR(out.position_mm.x(), 18.0 * 25.4, 1e-9);
  EXPECT_NEAR(out.position_mm.y(), -9.0 * 25.4, 1e-9);
  EXPECT_NEAR(out.position_mm.z(), 0.0, 1e-9);
  // Wire q = (0.70703, 0, 0, 0.70703) is M = R^T; the pose's rotation is its conjugate.
  EXPECT_NEAR(out.orientation.w(), std::sqrt(0.5), 2e-4);
  EXPECT_NEAR(out.orientation.z(), -std::sqrt(0.5), 2e-4);
}

TEST(BirdRecord, SynthesizedAngles) {  // docs/protocols.md §3.5: azimuth +90, elevation -45, roll +179.978
  const std::vector<std::uint8_t> rec{0x80, 0x20, 0x00, 0x70, 0x7F, 0x3F};
  bird::BirdRecord out;
  ASSERT_EQ(bird::decode_record(rec, {RecordFormat::angles}, kFs36, out), bird::RecordError::ok);
  const auto expected = lapnav::core::quaternion_from_euler_zyx(90 * kDeg, -45 * kDeg, 179.978 * kDeg);
  EXPECT_LT(rotation_distance(out.orientation, expected), 1e-3);
  EXPECT_FALSE(out.has_position);
}

TEST(BirdAngles, HalfAngleConstructionIsExactAtGimbalLock) {
  for (double el : {90.0, -90.0, 89.9999, -89.9999}) {
    for (double az : {-179.0, 0.0, 45.0, 170.0}) {
      const auto q = lapnav::core::quaternion_from_euler_zyx(az * kDeg, el * kDeg, 30 * kDeg);
      ASSERT_TRUE(q.coeffs().allFinite());
      EXPECT_NEAR(q.norm(), 1.0, 1e-12);
      const Eigen::Matrix3d r = (Eigen::AngleAxisd(az * kDeg, Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(el * kDeg, Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(30 * kDeg, Eigen::Vector3d::UnitX()))
                                    .toRotationMatrix();
      EXPECT_LT((q.toRotationMatrix() - r).norm(), 1e-12);
      // Back to angles and forward again gives the same rotation even where roll is lost.
      const Eigen::Vector3d a = lapnav::core::euler_zyx_from_quaternion(q);
      ASSERT_TRUE(a.allFinite());
      EXPECT_LT(rotation_distance(lapnav::core::quaternion_from_euler_zyx(a[0], a[1], a[2]), q), 1e-6);
    }
  }
}

TEST(BirdRecord, EveryFormatRoundTripsWithinFourteenBits) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> pos(-800, 800), u(-1, 1);
  const RecordFormat formats[] = {
      RecordFormat::position,           RecordFormat::angles,          RecordFormat::matrix,
      RecordFormat::position_angles,    RecordFormat::position_matrix, RecordFormat::quaternion,
      RecordFormat::position_quaternion};
  const double pos_step = kFs36 * 4 / 32768;  // one 14-bit step
  for (RecordFormat f : formats) {
    for (bool group : {false, true}) {
      const bird::RecordLayout layout{f, group, group};
      for (int trial = 0; trial < 300; ++trial) {
        bird::BirdRecord in;
        in.position_mm = {pos(rng), pos(rng), pos(rng)};
        in.orientation = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
        in.button = group ? 0x10 : 0;
        in.address = group ? 2 : 0;
        const auto wire = bird::encode_record(in, layout, kFs36);
        bird::BirdRecord out;
        ASSERT_EQ(bird::decode_record(std::span(wire).first(layout.bytes()), layout, kFs36, out), bird::RecordError::ok)
            << bird::to_string(f);
        if (bird::has_position(f)) {
          EXPECT_LE((out.position_mm - in.position_mm).cwiseAbs().maxCoeff(), pos_step / 2 + 1e-9);
        }
        // 14-bit angles: 180/8192 deg = 0.022 deg per step; matrix/quaternion elements 1/8192.
        if (bird::has_orientation(f)) {
          EXPECT_LT(rotation_distance(out.orientation, in.orientation), 0.06 * kDeg + 3e-4);
        }
        if (group) {
          EXPECT_EQ(out.address, 2);
        }
      }
    }
  }
}

TEST(BirdMatrix, NearestRotationEqualsTheSvdPolarFactor) {
  std::mt19937 rng(21);
  std::normal_distribution<double> noise(0, 0.02);
  std::uniform_real_distribution<double> u(-1, 1);
  // Real Flock output (IGSTK capture, bird 2): 0.036 off orthonormal.
  Eigen::Matrix3d real;
  real << 0.86193848, -0.20983887, 0.48254395, -0.04504395, -0.95288086, -0.26025391, 0.50390625, 0.22375488,
      -0.83581543;
  std::vector<Eigen::Matrix3d> cases{real};
  for (int i = 0; i < 200; ++i) {
    Eigen::Matrix3d m = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
    for (int k = 0; k < 9; ++k) m(k / 3, k % 3) += noise(rng);
    cases.push_back(m);
  }
  for (const auto& m : cases) {
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Matrix3d polar = svd.matrixU() * svd.matrixV().transpose();
    const Eigen::Matrix3d r = lapnav::core::nearest_rotation(m);
    EXPECT_LT((r - polar).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
  }
}

TEST(BirdRecord, RejectsAMatrixThatIsNotARotation) {
  bird::BirdRecord in;
  const bird::RecordLayout layout{RecordFormat::matrix};
  auto wire = bird::encode_record(in, layout, kFs36);
  bird::encode_word(0x2000, true, &wire[0]);  // R(0,0) = 0.25 instead of 1
  bird::BirdRecord out;
  EXPECT_EQ(bird::decode_record(std::span(wire).first(layout.bytes()), layout, kFs36, out),
            bird::RecordError::bad_rotation);
}

TEST(BirdFramer, ResynchronisesAfterLostBytesAndNeverEmitsAWrongRecord) {
  const bird::RecordLayout layout{RecordFormat::position_angles, false, true};
  std::mt19937 rng(5);
  std::vector<std::uint8_t> stream;
  std::vector<std::vector<std::uint8_t>> sent;
  for (int i = 0; i < 400; ++i) {
    bird::BirdRecord r;
    r.position_mm = {double(i % 50), -double(i % 30), 100.0};
    r.orientation = lapnav::core::quaternion_from_euler_zyx(0.01 * i, 0.2, -0.3);
    r.address = static_cast<std::uint8_t>(1 + i % 2);
    const auto w = bird::encode_record(r, layout, kFs36);
    std::vector<std::uint8_t> rec(w.begin(), w.begin() + static_cast<long>(layout.bytes()));
    sent.push_back(rec);
    if (i % 37 == 5) rec.erase(rec.begin() + 1 + static_cast<long>(rng() % (rec.size() - 1)));  // a lost byte
    stream.insert(stream.end(), rec.begin(), rec.end());
  }
  bird::RecordFramer framer(layout, 2);
  std::vector<std::vector<std::uint8_t>> got;
  // Feed in random chunk sizes, as a serial port delivers.
  for (std::size_t pos = 0; pos < stream.size();) {
    const std::size_t n = std::min<std::size_t>(1 + rng() % 40, stream.size() - pos);
    framer.push(std::span(stream).subspan(pos, n),
                [&](std::span<const std::uint8_t> r) { got.emplace_back(r.begin(), r.end()); });
    pos += n;
  }
  EXPECT_GT(framer.phasing_errors() + framer.bad_addresses(), 0u);
  // Each lost byte costs at most the damaged record and the one after it.
  EXPECT_GE(got.size(), sent.size() - 2 * (400 / 37 + 1));
  for (const auto& r : got)
    EXPECT_NE(std::find(sent.begin(), sent.end(), r), sent.end()) << "a record that was never sent";
}
