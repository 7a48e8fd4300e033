// Cost of the pose filter per update and per prediction, and of a pose-history lookup,
// against cv::KalmanFilter running the equivalent linear model in the same process (ratio):
//   full pose: 12 states (p, v, theta, w), 6 measurements (p, rotation vector), CV model;
//   position only: 6 states (p, v), 3 measurements.
// Writes build/reports/pose_filter_cost.csv. Goal: under 1 us per update in Release
// on one core, and at least 10x faster than the OpenCV baseline.
#include <benchmark/benchmark.h>

#include "timing_reporter.hpp"

#include <cstdio>
#include <filesystem>
#include <map>
#include <opencv2/video/tracking.hpp>
#include <string>
#include <vector>

#include "lapnav/core/filter/pose_filter.hpp"
#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/core/time/pose_history.hpp"
#include "lapnav/sim/sample_stream.hpp"

namespace core = lapnav::core;

namespace {
constexpr std::int64_t kPeriodNs = 25'000'000;

// Noisy readings of a still tool: cycling through them is seamless, and the filter's cost
// does not depend on the values.
const std::vector<core::ToolSample>& samples() {
  static const std::vector<core::ToolSample> s = [] {
    const lapnav::sim::SampleStream stream({.seed = 1, .motion_speed = 0.0});
    std::vector<core::ToolSample> v;
    for (std::uint64_t i = 0; i < 4096; ++i) v.push_back(stream.at(i).sample);
    return v;
  }();
  return s;
}

void run_updates(benchmark::State& st, core::PoseFilterConfig c, bool orientation) {
  core::PoseFilter f(c);
  std::vector<core::ToolSample> in = samples();
  for (auto& s : in) s.has_orientation = orientation;
  std::int64_t t = 0;
  std::size_t i = 0;
  for (auto _ : st) {
    core::ToolSample& s = in[i++ & 4095];
    s.t_sample_ns = t += kPeriodNs;
    benchmark::DoNotOptimize(f.update(s));
  }
  if (f.counters().accepted + f.counters().rejected_gate + f.counters().initialised !=
      static_cast<std::uint64_t>(st.iterations()))
    st.SkipWithError("filter refused samples");
}

void BM_PoseFilterUpdateCv(benchmark::State& st) { run_updates(st, {}, true); }
void BM_PoseFilterUpdateCa(benchmark::State& st) {
  run_updates(st, {.model = core::MotionModel::constant_acceleration}, true);
}
void BM_PoseFilterUpdateFiveDof(benchmark::State& st) {
  core::PoseFilterConfig c;
  c.five_dof = true;
  run_updates(st, c, true);
}
void BM_PoseFilterUpdatePositionOnly(benchmark::State& st) { run_updates(st, {}, false); }

void BM_PoseFilterPredict(benchmark::State& st) {
  core::PoseFilter f;
  std::int64_t t = 0;
  for (const auto& s0 : samples()) {
    core::ToolSample s = s0;
    s.t_sample_ns = t += kPeriodNs;
    (void)f.update(s);
  }
  std::int64_t dt = 0;
  for (auto _ : st) {
    dt = (dt + 1'000'000) % 50'000'000;
    benchmark::DoNotOptimize(f.predict(t + dt));
  }
}

void BM_PoseHistoryAt(benchmark::State& st) {
  core::PoseFilter f;
  core::PoseHistory h(512, 100'000'000);
  std::int64_t t = 0;
  for (const auto& s0 : samples()) {
    core::ToolSample s = s0;
    s.t_sample_ns = t += kPeriodNs;
    (void)f.update(s);
    (void)h.push(f.state());
  }
  std::int64_t q = t - 400 * kPeriodNs;
  for (auto _ : st) {
    q = q + 7'000'000 < t ? q + 7'000'000 : t - 400 * kPeriodNs;
    benchmark::DoNotOptimize(h.at(q));
  }
}

// The same linear CV model in OpenCV: n/2 positions (or rotation-vector components) and
// their rates, the first n/2 measured.
void run_opencv(benchmark::State& st, int n) {
  const int m = n / 2;
  cv::KalmanFilter kf(n, m, 0, CV_64F);
  cv::setIdentity(kf.transitionMatrix);
  const double dt = kPeriodNs * 1e-9;
  for (int i = 0; i < m; ++i) kf.transitionMatrix.at<double>(i, m + i) = dt;
  kf.measurementMatrix = cv::Mat::zeros(m, n, CV_64F);
  for (int i = 0; i < m; ++i) kf.measurementMatrix.at<double>(i, i) = 1;
  const double q = 52.0;  // the default responsiveness's q at 40 Hz (mm^2/s^3)
  kf.processNoiseCov = cv::Mat::zeros(n, n, CV_64F);
  for (int i = 0; i < m; ++i) {
    kf.processNoiseCov.at<double>(i, i) = q * dt * dt * dt / 3;
    kf.processNoiseCov.at<double>(i, m + i) = kf.processNoiseCov.at<double>(m + i, i) = q * dt * dt / 2;
    kf.processNoiseCov.at<double>(m + i, m + i) = q * dt;
  }
  cv::setIdentity(kf.measurementNoiseCov, cv::Scalar::all(0.084));
  cv::setIdentity(kf.errorCovPost, cv::Scalar::all(1.0));
  cv::Mat z(m, 1, CV_64F);
  std::size_t i = 0;
  for (auto _ : st) {
    const core::ToolSample& s = samples()[i++ & 4095];
    const Eigen::Vector3d rv = core::so3_log(s.orientation);
    for (int k = 0; k < m; ++k) z.at<double>(k) = k < 3 ? s.position_mm[k] : rv[k - 3];
    // Variable dt, as the real filter has: the transition is rebuilt every step.
    for (int k = 0; k < m; ++k) kf.transitionMatrix.at<double>(k, m + k) = dt;
    kf.predict();
    benchmark::DoNotOptimize(kf.correct(z).ptr<double>());
  }
}
void BM_OpenCvKalmanFullPose(benchmark::State& st) { run_opencv(st, 12); }
void BM_OpenCvKalmanPositionOnly(benchmark::State& st) { run_opencv(st, 6); }

BENCHMARK(BM_PoseFilterUpdateCv);
BENCHMARK(BM_PoseFilterUpdateCa);
BENCHMARK(BM_PoseFilterUpdateFiveDof);
BENCHMARK(BM_PoseFilterUpdatePositionOnly);
BENCHMARK(BM_PoseFilterPredict);
BENCHMARK(BM_PoseHistoryAt);
BENCHMARK(BM_OpenCvKalmanFullPose);
BENCHMARK(BM_OpenCvKalmanPositionOnly);

void write_report(const lapnav::bench::Timings& t, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return;
  std::fprintf(f, "benchmark,ns,opencv_baseline,ns_baseline,speedup\n");
  const std::map<std::string, std::string> baseline = {
      {"BM_PoseFilterUpdateCv", "BM_OpenCvKalmanFullPose"},
      {"BM_PoseFilterUpdateCa", "BM_OpenCvKalmanFullPose"},
      {"BM_PoseFilterUpdateFiveDof", "BM_OpenCvKalmanFullPose"},
      {"BM_PoseFilterUpdatePositionOnly", "BM_OpenCvKalmanPositionOnly"},
      {"BM_PoseFilterPredict", "BM_OpenCvKalmanFullPose"},
      {"BM_PoseHistoryAt", "BM_OpenCvKalmanFullPose"}};
  std::printf("\n%-34s %9s %12s\n", "", "ns", "x faster");
  for (const auto& [name, base] : baseline) {
    if (!t.count(name) || !t.count(base)) continue;
    const double ns = t.at(name).real_ns, nb = t.at(base).real_ns;
    std::fprintf(f, "%s,%.1f,%s,%.1f,%.2f\n", name.c_str(), ns, base.c_str(), nb, nb / ns);
    std::printf("%-34s %9.1f %9.1fx than %s\n", name.c_str(), ns, nb / ns, base.c_str());
  }
  std::fclose(f);
}
}  // namespace

int main(int argc, char** argv) {
  return lapnav::bench::run_benchmarks(argc, argv, "pose_filter_cost.csv", write_report);
}
