// Error against lag (docs/testing.md "Error against run time"): raw samples, a moving
// average, exponential smoothing and the pose filter at several settings, on the simulated
// Aurora-like stream (40 Hz, 0.5 mm and 0.3 deg RMS) with known truth. For each:
//   lag_ms: the time shift that best aligns the output with the truth (its effective lag);
//   rms_*: error against the truth at the sample times (lag included), on a moving tool;
//   jitter_*: error on a still tool (noise only); ns_per_sample: its cost here.
// Writes build/reports/filter_error_vs_lag.csv and prints the goals: the filter on
// or below every other curve, and at no more than 5 ms lag half the raw jitter.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <functional>
#include <numbers>
#include <string>
#include <vector>

#include "lapnav/core/filter/pose_filter.hpp"
#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/sim/sample_stream.hpp"

namespace core = lapnav::core;
namespace sim = lapnav::sim;

namespace {
constexpr double kDeg = 180 / std::numbers::pi;
constexpr int kMoving = 6000, kStill = 4000;

// One smoothing method: sample in, pose out.
using Smoother = std::function<core::Pose(const core::ToolSample&)>;

struct Point {
  std::string stream, method, setting;
  double lag_ms, rms_p, rms_r, jitter_p, jitter_r, ns;
};

Smoother raw() {
  return [](const core::ToolSample& s) { return core::Pose{s.orientation, s.position_mm}; };
}

Smoother moving_average(std::size_t n) {
  auto window = std::make_shared<std::deque<core::ToolSample>>();
  return [window, n](const core::ToolSample& s) {
    window->push_back(s);
    if (window->size() > n) window->pop_front();
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    std::vector<Eigen::Quaterniond> qs;
    for (const auto& w : *window) p += w.position_mm, qs.push_back(w.orientation);
    return core::Pose{core::average_rotation(qs).value(), p / static_cast<double>(window->size())};
  };
}

Smoother exponential(double alpha) {
  auto state = std::make_shared<std::optional<core::Pose>>();
  return [state, alpha](const core::ToolSample& s) {
    if (!*state) *state = core::Pose{s.orientation, s.position_mm};
    core::Pose& p = **state;
    p.translation_mm += alpha * (s.position_mm - p.translation_mm);
    p.rotation = core::slerp(p.rotation, s.orientation, alpha);
    return p;
  };
}

Smoother filter(core::PoseFilterConfig c) {
  auto f = std::make_shared<core::PoseFilter>(c);
  return [f](const core::ToolSample& s) {
    (void)f->update(s);
    return f->state().T_field_sensor;
  };
}

Point measure(const std::string& stream_name, double speed, const std::string& method, const std::string& setting,
              const std::function<Smoother()>& make) {
  Point pt{stream_name, method, setting, 0, 0, 0, 0, 0, 0};
  const sim::SampleStream moving({.seed = 21, .motion_speed = speed});
  std::vector<core::ToolSample> in;
  for (int i = 0; i < kMoving; ++i) in.push_back(moving.at(static_cast<std::uint64_t>(i)).sample);
  Smoother sm = make();
  std::vector<core::Pose> out;
  out.reserve(in.size());
  const auto t0 = std::chrono::steady_clock::now();
  for (const auto& s : in) out.push_back(sm(s));
  pt.ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count() / kMoving;
  const int skip = 80;
  double best = INFINITY;
  for (int lag_ms = -20; lag_ms <= 200; ++lag_ms) {
    double e = 0;
    for (int i = skip; i < kMoving; ++i)
      e +=
          (out[i].translation_mm - moving.truth_at(moving.t_ns(i) - lag_ms * 1'000'000LL).translation_mm).squaredNorm();
    if (e < best) best = e, pt.lag_ms = lag_ms;
  }
  double ep = 0, er = 0;
  for (int i = skip; i < kMoving; ++i) {
    const core::Pose truth = moving.truth_at(moving.t_ns(i));
    ep += (out[i].translation_mm - truth.translation_mm).squaredNorm();
    er += std::pow(core::angle_between(out[i].rotation, truth.rotation), 2);
  }
  pt.rms_p = std::sqrt(ep / (kMoving - skip));
  pt.rms_r = std::sqrt(er / (kMoving - skip)) * kDeg;
  const sim::SampleStream still({.seed = 22, .motion_speed = 0.0});
  Smoother ss = make();
  double jp = 0, jr = 0;
  for (int i = 0; i < kStill; ++i) {
    const auto s = still.at(static_cast<std::uint64_t>(i));
    const core::Pose p = ss(s.sample);
    if (i < skip) continue;
    jp += (p.translation_mm - s.truth.translation_mm).squaredNorm();
    jr += std::pow(core::angle_between(p.rotation, s.truth.rotation), 2);
  }
  pt.jitter_p = std::sqrt(jp / (kStill - skip));
  pt.jitter_r = std::sqrt(jr / (kStill - skip)) * kDeg;
  return pt;
}

}  // namespace

int main() {
  std::vector<Point> points;
  for (auto [name, speed] : {std::pair{"laparoscope", 0.4}, std::pair{"fast", 1.0}}) {
    points.push_back(measure(name, speed, "raw", "-", raw));
    for (std::size_t n : {2, 3, 4, 6, 8, 12, 16})
      points.push_back(
          measure(name, speed, "moving_average", "N=" + std::to_string(n), [n] { return moving_average(n); }));
    for (double a : {0.8, 0.6, 0.45, 0.3, 0.2, 0.12, 0.07})
      points.push_back(measure(name, speed, "exponential", "alpha=" + std::to_string(a).substr(0, 4),
                               [a] { return exponential(a); }));
    for (auto model : {core::MotionModel::constant_velocity, core::MotionModel::constant_acceleration})
      for (double f : {0.5, 0.8, 1.2, 1.6, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0}) {
        core::PoseFilterConfig c;
        c.model = model;
        c.responsiveness_hz = f;
        char setting[32];
        std::snprintf(setting, sizeof setting, "%.1f Hz", f);
        points.push_back(measure(name, speed, model == core::MotionModel::constant_velocity ? "filter_cv" : "filter_ca",
                                 setting, [c] { return filter(c); }));
      }
  }
  std::filesystem::create_directories("build/reports");
  std::FILE* csv = std::fopen("build/reports/filter_error_vs_lag.csv", "w");
  if (!csv) return 1;
  std::fprintf(csv,
               "stream,method,setting,lag_ms,rms_position_mm,rms_rotation_deg,jitter_position_mm,jitter_rotation_deg,"
               "ns_per_sample\n");
  std::printf("%-12s %-15s %-11s %7s %8s %8s %8s %8s %8s\n", "stream", "method", "setting", "lag ms", "rms mm",
              "rms deg", "jit mm", "jit deg", "ns");
  for (const auto& p : points) {
    std::fprintf(csv, "%s,%s,%s,%.0f,%.4f,%.4f,%.4f,%.4f,%.0f\n", p.stream.c_str(), p.method.c_str(), p.setting.c_str(),
                 p.lag_ms, p.rms_p, p.rms_r, p.jitter_p, p.jitter_r, p.ns);
    std::printf("%-12s %-15s %-11s %7.0f %8.3f %8.3f %8.3f %8.3f %8.0f\n", p.stream.c_str(), p.method.c_str(),
                p.setting.c_str(), p.lag_ms, p.rms_p, p.rms_r, p.jitter_p, p.jitter_r, p.ns);
  }
  std::fclose(csv);
  // Goals. Dominance: every other method's (lag, error) point has a filter point at no more
  // lag (1 ms: the lag grid) and no more error, in position and in rotation.
  for (const char* stream : {"laparoscope", "fast"}) {
    int others = 0, dominated = 0;
    for (const auto& b : points) {
      if (b.stream != stream || b.method.rfind("filter", 0) == 0) continue;
      ++others;
      for (const auto& f : points)
        if (f.stream == stream && f.method == "filter_cv" && f.lag_ms <= b.lag_ms + 1 && f.rms_p <= b.rms_p &&
            f.rms_r <= b.rms_r) {
          ++dominated;
          break;
        }
    }
    std::printf("\n%s: the CV filter is on or below %d of the %d other points (position and rotation)\n", stream,
                dominated, others);
    const Point* rawp = nullptr;
    for (const auto& p : points)
      if (p.stream == stream && p.method == "raw") rawp = &p;
    for (const auto& f : points)
      if (f.stream == stream && f.method == "filter_cv" && std::abs(f.lag_ms) <= 5 &&
          f.jitter_p <= 0.5 * rawp->jitter_p && f.jitter_r <= 0.5 * rawp->jitter_r)
        std::printf("%s: filter_cv %s halves the raw jitter (%.3f of %.3f mm, %.3f of %.3f deg) at %.0f ms lag\n",
                    stream, f.setting.c_str(), f.jitter_p, rawp->jitter_p, f.jitter_r, rawp->jitter_r, f.lag_ms);
  }
  return 0;
}
