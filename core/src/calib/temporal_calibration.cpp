#include "lapnav/core/calib/temporal_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::core::calib {
namespace {

constexpr double kStepS = 1e-3;  // the common grid

struct Signal {
  std::vector<double> t_s, speed;  // angular speed (rad/s) at the midpoints of consecutive poses
};

Result<Signal> angular_speed(const std::vector<TimedPose>& p, const char* which) {
  if (p.size() < 20)
    return Error{ErrorKind::ill_conditioned, std::string("the ") + which + " recording holds " +
                                                 std::to_string(p.size()) +
                                                 " poses; temporal calibration needs at least 20"};
  Signal s;
  for (std::size_t i = 1; i < p.size(); ++i) {
    const double dt = static_cast<double>(p[i].t_ns - p[i - 1].t_ns) * 1e-9;
    if (!(dt > 0))
      return invalid(std::string("the ") + which + " poses are not in time order at pose " + std::to_string(i));
    if (!p[i].pose.is_finite())
      return invalid(std::string("the ") + which + " pose " + std::to_string(i) + " is not finite");
    s.t_s.push_back(static_cast<double>(p[i - 1].t_ns + p[i].t_ns) * 0.5e-9);
    s.speed.push_back(angle_between(p[i - 1].pose.rotation, p[i].pose.rotation) / dt);
  }
  return s;
}

double at(const Signal& s, double t) {  // linear interpolation; callers stay inside
  const auto it = std::upper_bound(s.t_s.begin(), s.t_s.end(), t);
  const auto k = static_cast<std::size_t>(std::clamp<long>(it - s.t_s.begin(), 1, static_cast<long>(s.t_s.size()) - 1));
  const double f = (t - s.t_s[k - 1]) / (s.t_s[k] - s.t_s[k - 1]);
  return (1 - f) * s.speed[k - 1] + f * s.speed[k];
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  double ma = 0, mb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) ma += a[i], mb += b[i];
  ma /= n, mb /= n;
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0;
}

struct Peak {
  double offset_s = 0, correlation = -1;
  bool at_edge = false;
};

// The offset in [-max, max] that best correlates video(t) with tracker(t + offset), over the
// video times [t0, t1] (which, shifted by any searched offset, the tracker covers).
Peak best_offset(const Signal& tracker, const Signal& video, double t0, double t1, double max_s) {
  const int steps = static_cast<int>(std::lround(max_s / kStepS));
  const auto n = static_cast<std::size_t>((t1 - t0) / kStepS) + 1;
  std::vector<double> v(n), tracker_grid(n + static_cast<std::size_t>(2 * steps));
  for (std::size_t i = 0; i < n; ++i) v[i] = at(video, t0 + static_cast<double>(i) * kStepS);
  for (std::size_t i = 0; i < tracker_grid.size(); ++i)
    tracker_grid[i] = at(tracker, t0 - steps * kStepS + static_cast<double>(i) * kStepS);
  std::vector<double> c(static_cast<std::size_t>(2 * steps + 1));
  std::vector<double> tr(n);
  for (int k = -steps; k <= steps; ++k) {
    std::copy_n(tracker_grid.begin() + (k + steps), n, tr.begin());
    c[static_cast<std::size_t>(k + steps)] = pearson(v, tr);
  }
  const auto best = static_cast<int>(std::max_element(c.begin(), c.end()) - c.begin());
  Peak p;
  p.correlation = c[static_cast<std::size_t>(best)];
  p.at_edge = best == 0 || best == 2 * steps;
  double frac = 0;
  if (!p.at_edge) {  // the parabola through the peak and its neighbours
    const double l = c[static_cast<std::size_t>(best - 1)], m = c[static_cast<std::size_t>(best)],
                 r = c[static_cast<std::size_t>(best + 1)];
    const double den = l - 2 * m + r;
    if (den < 0) frac = 0.5 * (l - r) / den;
  }
  p.offset_s = (best - steps + frac) * kStepS;
  return p;
}

}  // namespace

std::optional<Pose> pose_at(const std::vector<TimedPose>& series, std::int64_t t, std::int64_t max_gap_ns) {
  const auto after =
      std::lower_bound(series.begin(), series.end(), t, [](const TimedPose& p, std::int64_t x) { return p.t_ns < x; });
  if (after == series.end()) return std::nullopt;
  if (after->t_ns == t) return after->pose;
  if (after == series.begin()) return std::nullopt;
  const TimedPose& a = *(after - 1);
  const TimedPose& b = *after;
  if (b.t_ns - a.t_ns > max_gap_ns) return std::nullopt;
  const double f = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  return Pose{slerp(a.pose.rotation, b.pose.rotation, f), (1 - f) * a.pose.translation_mm + f * b.pose.translation_mm};
}

Result<TemporalCalibration> calibrate_temporal(const std::vector<TimedPose>& tracker_poses,
                                               const std::vector<TimedPose>& camera_poses, const TemporalOptions& o) {
  auto tracker = angular_speed(tracker_poses, "tracker");
  if (!tracker) return tracker.error();
  auto video = angular_speed(camera_poses, "camera");
  if (!video) return video.error();
  const double max_s = o.max_offset_ms * 1e-3;
  const double t0 = std::max(video.value().t_s.front(), tracker.value().t_s.front() + max_s);
  const double t1 = std::min(video.value().t_s.back(), tracker.value().t_s.back() - max_s);
  if (t1 - t0 < 5.0)
    return Error{ErrorKind::ill_conditioned, "the recordings overlap by too little (less than 5 s beyond the +-" +
                                                 std::to_string(static_cast<int>(o.max_offset_ms)) + " ms searched)"};
  // The motion's speed over 0.2 s steps, where per-frame noise no longer counts as motion.
  double sum2 = 0, n = 0;
  for (std::size_t i = 0, j = 0; i < camera_poses.size(); ++i) {
    while (j < camera_poses.size() && camera_poses[j].t_ns < camera_poses[i].t_ns + 200'000'000) ++j;
    if (j == camera_poses.size()) break;
    const double dt = static_cast<double>(camera_poses[j].t_ns - camera_poses[i].t_ns) * 1e-9;
    sum2 += std::pow(angle_between(camera_poses[i].pose.rotation, camera_poses[j].pose.rotation) / dt, 2), ++n;
  }
  const double rms_deg_s = std::sqrt(sum2 / std::max(n, 1.0)) * 180 / std::numbers::pi;
  if (rms_deg_s < o.min_speed_deg_s) {
    char s[160];
    std::snprintf(
        s, sizeof s,
        "too little motion: the camera turned at %.1f deg/s RMS; move the laparoscope faster (%.0f deg/s or more)",
        rms_deg_s, o.min_speed_deg_s);
    return Error{ErrorKind::ill_conditioned, s};
  }
  const Peak whole = best_offset(tracker.value(), video.value(), t0, t1, max_s);
  if (whole.at_edge)
    return Error{ErrorKind::ill_conditioned, "the best match lies at the edge of the +-" +
                                                 std::to_string(static_cast<int>(o.max_offset_ms)) + " ms searched"};
  if (whole.correlation < o.min_correlation) {
    char s[160];
    std::snprintf(s, sizeof s, "the tracked and the seen motion do not match (correlation %.2f, at least %.2f needed)",
                  whole.correlation, o.min_correlation);
    return Error{ErrorKind::ill_conditioned, s};
  }
  // Five consecutive segments: their spread, over sqrt(5), is the whole estimate's sd.
  constexpr int kSegments = 5;
  std::vector<double> parts;
  const double len = (t1 - t0) / kSegments;
  for (int k = 0; k < kSegments; ++k)
    if (const Peak p = best_offset(tracker.value(), video.value(), t0 + k * len, t0 + (k + 1) * len, max_s); !p.at_edge)
      parts.push_back(p.offset_s);
  if (parts.size() < 3)
    return Error{ErrorKind::ill_conditioned,
                 "the recording's parts do not each show a clear match, so the offset's uncertainty "
                 "is unknown: record longer, or with more motion"};
  double mean = 0, var = 0;
  for (double p : parts) mean += p / static_cast<double>(parts.size());
  for (double p : parts) var += (p - mean) * (p - mean) / static_cast<double>(parts.size() - 1);
  TemporalCalibration c;
  c.offset_ms = whole.offset_s * 1e3;
  c.sd_ms = std::sqrt(var / static_cast<double>(parts.size())) * 1e3;
  c.correlation = whole.correlation;
  c.overlap_s = t1 - t0;
  return c;
}

}  // namespace lapnav::core::calib
