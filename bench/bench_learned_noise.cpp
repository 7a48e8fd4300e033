// The measurement noise the pose filter learns online (core/filter/measurement_noise.hpp), on
// the simulated Aurora-like stream (40 Hz, hand-held laparoscope motion, quality nominal) with
// known truth. Two reports in build/reports:
//   learned_noise_levels.csv: the filtered position and rotation RMS error over the raw at 1, 2
//     and 4 times the configured noise, for the filter as configured without learning, with
//     learning (the default), and set by hand to the true noise;
//   learned_noise_window.csv: error against run time for the window: how much the estimate
//     wanders on steady noise (RMS and greatest relative error after the first 10 s, 5 seeds),
//     how long it takes to follow a step of the noise up (x1 to x3) and down (x3 to x1) to
//     within 15 % first, and the filter's cost per sample against the filter without learning, run
//     here in the same process.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include "lapnav/core/filter/pose_filter.hpp"
#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/sim/sample_stream.hpp"

namespace core = lapnav::core;
namespace sim = lapnav::sim;

namespace {
constexpr double kDeg = std::numbers::pi / 180;
constexpr int kSamples = 4000, kSettle = 400;  // 100 s at 40 Hz; the first 10 s not counted
constexpr double kLaparoscope = 0.4;

double position_sigma(double factor) { return factor * 0.5 / std::sqrt(3.0); }
double rotation_sigma(double factor) { return factor * 0.3 * kDeg / std::sqrt(3.0); }

sim::SampleStreamConfig noisy(double factor, std::uint64_t seed) {
  return {
      .seed = seed, .motion_speed = kLaparoscope, .position_rms_mm = 0.5 * factor, .rotation_rms_deg = 0.3 * factor};
}

std::vector<core::ToolSample> samples(const sim::SampleStreamConfig& sc) {
  const sim::SampleStream stream(sc);
  std::vector<core::ToolSample> out;
  for (int i = 0; i < kSamples; ++i) out.push_back(stream.at(static_cast<std::uint64_t>(i)).sample);
  return out;
}

struct Ratios {
  double position, rotation;
};

Ratios filtered_over_raw(const sim::SampleStreamConfig& sc, const core::PoseFilterConfig& fc) {
  const sim::SampleStream stream(sc);
  core::PoseFilter f(fc);
  double rp = 0, rr = 0, fp = 0, fr = 0;
  for (int i = 0; i < kSamples; ++i) {
    const auto s = stream.at(static_cast<std::uint64_t>(i));
    (void)f.update(s.sample);
    if (i < kSettle) continue;
    rp += (s.sample.position_mm - s.truth.translation_mm).squaredNorm();
    rr += std::pow(core::angle_between(s.sample.orientation, s.truth.rotation), 2);
    fp += (f.state().T_field_sensor.translation_mm - s.truth.translation_mm).squaredNorm();
    fr += std::pow(core::angle_between(f.state().T_field_sensor.rotation, s.truth.rotation), 2);
  }
  return {std::sqrt(fp / rp), std::sqrt(fr / rr)};
}

struct Wander {
  double rms = 0, greatest = 0;
};

// Relative error of the learned position and rotation sigma, pooled, on steady noise x2.
Wander wander(double window_s) {
  Wander w;
  double sum = 0;
  int n = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const auto in = samples(noisy(2.0, seed));
    core::PoseFilter f({.noise_window_s = window_s});
    for (int i = 0; i < kSamples; ++i) {
      (void)f.update(in[i]);
      if (i < kSettle) continue;
      for (double e : {*f.noise().learned.position_sigma_mm / position_sigma(2) - 1,
                       *f.noise().learned.rotation_sigma_rad / rotation_sigma(2) - 1}) {
        sum += e * e, ++n;
        w.greatest = std::max(w.greatest, std::abs(e));
      }
    }
  }
  w.rms = std::sqrt(sum / n);
  return w;
}

// Seconds from a step of the noise, half-way through, until both learned sigmas are first
// within 15 % of the new truth (the wander says how far they stray after); NAN: never.
double follow_s(double window_s, double before, double after) {
  sim::SampleStreamConfig sc = noisy(before, 8);
  const int half = kSamples / 2;
  sc.noisier_from_ns = sim::SampleStream(sc).t_ns(half);
  sc.noise_factor = after / before;
  const auto in = samples(sc);
  core::PoseFilter f({.noise_window_s = window_s});
  for (int i = 0; i < kSamples; ++i) {
    (void)f.update(in[i]);
    if (i >= half && std::abs(f.noise().learned.position_sigma_mm.value_or(NAN) / position_sigma(after) - 1) <= 0.15 &&
        std::abs(f.noise().learned.rotation_sigma_rad.value_or(NAN) / rotation_sigma(after) - 1) <= 0.15)
      return (i - half) / sc.rate_hz;
  }
  return NAN;
}

double ns_per_sample(const core::PoseFilterConfig& c) {
  const auto in = samples(noisy(2.0, 3));
  double best = INFINITY;
  for (int rep = 0; rep < 5; ++rep) {
    core::PoseFilter f(c);
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& s : in) (void)f.update(s);
    best = std::min(best, std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count() /
                              static_cast<double>(in.size()));
  }
  return best;
}

}  // namespace

int main() {
  std::filesystem::create_directories("build/reports");
  std::FILE* levels = std::fopen("build/reports/learned_noise_levels.csv", "w");
  std::FILE* windows = std::fopen("build/reports/learned_noise_window.csv", "w");
  if (!levels || !windows) return 1;
  std::fprintf(levels, "noise,filter,position_over_raw,rotation_over_raw\n");
  std::printf("%-6s %-22s %10s %10s\n", "noise", "filter", "position", "rotation");
  for (double factor : {1.0, 2.0, 4.0}) {
    core::PoseFilterConfig fixed, by_hand;
    fixed.learn_noise = by_hand.learn_noise = false;
    by_hand.position_sigma_mm = position_sigma(factor);
    by_hand.rotation_sigma_rad = rotation_sigma(factor);
    for (auto [name, c] : {std::pair{"configured (not learned)", fixed}, std::pair{"learned", core::PoseFilterConfig{}},
                           std::pair{"set by hand to the truth", by_hand}}) {
      const Ratios r = filtered_over_raw(noisy(factor, 5), c);
      std::fprintf(levels, "x%.0f,%s,%.3f,%.3f\n", factor, name, r.position, r.rotation);
      std::printf("x%-5.0f %-22s %10.3f %10.3f\n", factor, name, r.position, r.rotation);
    }
  }
  const double without = ns_per_sample({.learn_noise = false});
  std::fprintf(windows,
               "window_s,wander_rms_pct,wander_greatest_pct,follow_up_s,follow_down_s,ns_per_sample,cost_ratio\n");
  std::printf("\n%-8s %10s %10s %8s %8s %8s %6s\n", "window", "wander %", "greatest", "up s", "down s", "ns", "ratio");
  for (double window_s : {1.0, 2.0, 4.0, 8.0}) {
    const Wander w = wander(window_s);
    const double up = follow_s(window_s, 1, 3), down = follow_s(window_s, 3, 1);
    const double ns = ns_per_sample({.noise_window_s = window_s});
    std::fprintf(windows, "%.0f,%.1f,%.1f,%.2f,%.2f,%.0f,%.2f\n", window_s, 100 * w.rms, 100 * w.greatest, up, down, ns,
                 ns / without);
    std::printf("%-8.0f %10.1f %10.1f %8.2f %8.2f %8.0f %6.2f\n", window_s, 100 * w.rms, 100 * w.greatest, up, down, ns,
                ns / without);
  }
  std::fclose(levels);
  std::fclose(windows);
  return 0;
}
