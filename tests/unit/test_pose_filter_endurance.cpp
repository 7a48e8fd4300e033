// The pose filter over many consecutive updates (docs/testing.md "Numerical stability"): a
// still tool with uniform noise, so any drift of the covariance or the quaternion shows. The
// suite runs half a million updates; scripts/soak runs ten million (LAPNAV_ENDURANCE_UPDATES),
// which take minutes under the sanitizers.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include <charconv>
#include <cstdlib>
#include <cstring>

#include "lapnav/core/filter/pose_filter.hpp"
#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::core {
namespace {

constexpr std::int64_t kMs = 1'000'000;

// LAPNAV_ENDURANCE_UPDATES, or half a million; 0 when it is not a whole number.
std::int64_t updates() {
  const char* n = std::getenv("LAPNAV_ENDURANCE_UPDATES");
  if (!n) return 500'000;
  std::int64_t v = 0;
  const char* end = n + std::strlen(n);
  const auto [p, ec] = std::from_chars(n, end, v);
  return ec == std::errc() && p == end ? v : 0;
}

TEST(PoseFilter, ManyUpdatesStaySound) {
  const std::int64_t n = updates();
  ASSERT_GT(n, 1000) << "LAPNAV_ENDURANCE_UPDATES must be a whole number above 1000";
  PoseFilter f;
  ToolSample s;
  s.status = ToolStatus::ok;
  s.has_position = s.has_orientation = true;
  s.position_mm = {100, -50, -200};
  s.orientation = quaternion_from_euler_zyx(0.3, 0.2, 0.1);
  const Eigen::Vector3d centre = s.position_mm;
  std::uint64_t state = 1;
  auto noise = [&] {  // xorshift: cheap, so the filter dominates the run time
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return (static_cast<double>(state >> 11) / 9007199254740992.0 - 0.5) * 1.0;
  };
  for (std::int64_t i = 0; i < n; ++i) {
    s.t_sample_ns = i * 25 * kMs;
    s.position_mm = centre + Eigen::Vector3d(noise(), noise(), noise());
    (void)f.update(s);
  }
  const FilteredPose st = f.state();
  ASSERT_TRUE(st.T_field_sensor.is_finite() && st.velocity_mm_s.allFinite());
  EXPECT_NEAR(st.T_field_sensor.rotation.norm(), 1.0, 1e-12);
  const Eigen::Matrix<double, 6, 6> pr = f.rotation_covariance();
  const Eigen::Matrix2d pp = f.position_covariance().topLeftCorner<2, 2>();
  EXPECT_EQ(pr, pr.transpose());
  using Llt6 = Eigen::LLT<Eigen::Matrix<double, 6, 6>>;
  EXPECT_EQ(Llt6(pr).info(), Eigen::Success);
  EXPECT_EQ(Eigen::LLT<Eigen::Matrix2d>(pp).info(), Eigen::Success);
  EXPECT_LT(angle_between(st.T_field_sensor.rotation, s.orientation), 1e-3);
  EXPECT_EQ(f.counters().accepted + f.counters().rejected_gate + f.counters().initialised,
            static_cast<std::uint64_t>(n));
  EXPECT_LT((f.state().T_field_sensor.translation_mm - centre).norm(), 0.5);
  EXPECT_LT(f.state().position_sigma_mm, 0.29);
}

}  // namespace
}  // namespace lapnav::core
