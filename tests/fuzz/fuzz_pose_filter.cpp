// libFuzzer: the pose filter and history fed arbitrary sample sequences (times that jump,
// repeat and go back; NaN, infinite, huge and non-unit values; gaps; missing tools). Whatever
// comes in, the state stays finite with a unit quaternion and a symmetric covariance, and
// every answer the history gives (smoothed with the filter's steps) is finite, as is the noise
// it learns.
#include <cmath>
#include <cstdint>
#include <cstring>

#include "lapnav/core/filter/pose_filter.hpp"
#include "lapnav/core/time/pose_history.hpp"

namespace {
template <class T>
T take(const std::uint8_t*& p, const std::uint8_t* end) {
  T v{};
  if (static_cast<std::size_t>(end - p) >= sizeof(T)) {
    std::memcpy(&v, p, sizeof(T));
    p += sizeof(T);
  } else {
    p = end;
  }
  return v;
}

void check(const lapnav::core::FilteredPose& s) {
  if (!s.T_field_sensor.is_finite() || !s.velocity_mm_s.allFinite() || !s.angular_velocity_rad_s.allFinite() ||
      std::abs(s.T_field_sensor.rotation.norm() - 1) > 1e-9 || !std::isfinite(s.position_sigma_mm) ||
      !std::isfinite(s.rotation_sigma_rad))
    __builtin_trap();
}
// The learned noise: empty or finite, and the ratios the filter uses within their bounds.
void check(const lapnav::core::FilterNoise& n) {
  for (const auto& sigma : {n.learned.position_sigma_mm, n.learned.rotation_sigma_rad})
    if (sigma && !(std::isfinite(*sigma) && *sigma >= 0)) __builtin_trap();
  for (double ratio : {n.position_ratio, n.rotation_ratio})
    if (!(ratio >= 1 && ratio <= lapnav::core::PoseFilterConfig{}.noise_max_ratio)) __builtin_trap();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace lapnav::core;
  const std::uint8_t* p = data;
  const std::uint8_t* end = data + size;
  const std::uint8_t mode = take<std::uint8_t>(p, end);
  PoseFilterConfig c;
  c.model = mode & 1 ? MotionModel::constant_acceleration : MotionModel::constant_velocity;
  c.five_dof = mode & 2;
  PoseFilter f(c);
  PoseHistory h(16, c.horizon_ns, c.smoothing_steps);
  std::int64_t t = 0;
  while (p < end) {
    ToolSample s;
    t += static_cast<std::int64_t>(take<std::int32_t>(p, end)) * 1000;  // steps of +-2000 s
    s.t_sample_ns = t;
    const std::uint8_t kind = take<std::uint8_t>(p, end);
    s.status = kind & 1 ? ToolStatus::ok : ToolStatus::missing;
    s.has_position = kind & 2;
    s.has_orientation = kind & 4;
    for (int i = 0; i < 3; ++i) s.position_mm[i] = take<double>(p, end);
    s.orientation =
        Eigen::Quaterniond(take<float>(p, end), take<float>(p, end), take<float>(p, end), take<float>(p, end));
    if (kind & 8) s.orientation.normalize();  // most real input is unit; keep both kinds
    if (kind & 16) s.quality = take<float>(p, end);
    const UpdateOutcome o = f.update(s);
    if (f.initialised()) check(f.state());
    check(f.noise());
    if (o == UpdateOutcome::accepted || o == UpdateOutcome::initialised || o == UpdateOutcome::rejected_gate) {
      const FilterStep step = f.step();
      (void)h.push(f.state(), &step);
    }
    const auto a = h.at(t - static_cast<std::int64_t>(take<std::uint16_t>(p, end)) * 100'000);
    if (a.ok()) check(a.pose);
    const auto pr = f.predict(t + static_cast<std::int64_t>(take<std::uint16_t>(p, end)) * 10'000);
    if (pr.ok()) check(pr.pose);
  }
  const auto rc = f.rotation_covariance();
  if (!rc.allFinite() || (rc - rc.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1 + rc.cwiseAbs().maxCoeff()))
    __builtin_trap();
  return 0;
}
