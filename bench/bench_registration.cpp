// Cost of fiducial registration: not a bottleneck, but measured. For N fiducials,
// against the bare Eigen::umeyama call on the same points in the same process (ratio):
//   rigid_fit: umeyama with the checks (centred extents, finiteness, a proper rotation);
//   register_fiducials: the whole report (residuals, N leave-one-out fits, warnings, targets);
//   predicted_tre_mm: Fitzpatrick's TRE at one target.
// Writes build/reports/registration_cost.csv.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <random>

#include "lapnav/core/registration/point_registration.hpp"
#include "timing_reporter.hpp"

namespace core = lapnav::core;
namespace reg = lapnav::core::registration;

namespace {

struct Scene {
  std::vector<Eigen::Vector3d> ct, field;
  std::vector<reg::Fiducial> ct_named, field_named, targets;
};

Scene scene(int n) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-120, 120);
  std::normal_distribution<double> noise(0, 0.3);
  const core::Pose truth{Eigen::Quaterniond(Eigen::AngleAxisd(1.3, Eigen::Vector3d(1, 2, 3).normalized())),
                         {10, -400, 900}};
  Scene s;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng) - 250, 0.5 * u(rng) - 150);
    s.ct.push_back(p);
    s.field.push_back(truth.apply(p) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    s.ct_named.push_back({"F" + std::to_string(i), s.ct.back()});
    s.field_named.push_back({"F" + std::to_string(i), s.field.back()});
  }
  s.targets = {{"tumour", {-40, -250, -130}}};
  return s;
}

void BM_UmeyamaBaseline(benchmark::State& st) {
  const Scene s = scene(static_cast<int>(st.range(0)));
  Eigen::Matrix3Xd a(3, st.range(0)), b(3, st.range(0));
  for (Eigen::Index i = 0; i < st.range(0); ++i)
    a.col(i) = s.ct[static_cast<std::size_t>(i)], b.col(i) = s.field[static_cast<std::size_t>(i)];
  for (auto _ : st) benchmark::DoNotOptimize(Eigen::umeyama(a, b, false));
}

void BM_RigidFit(benchmark::State& st) {
  const Scene s = scene(static_cast<int>(st.range(0)));
  for (auto _ : st) benchmark::DoNotOptimize(reg::rigid_fit(s.ct, s.field));
}

void BM_RegisterFiducials(benchmark::State& st) {
  const Scene s = scene(static_cast<int>(st.range(0)));
  for (auto _ : st) benchmark::DoNotOptimize(reg::register_fiducials(s.ct_named, s.field_named, s.targets));
}

void BM_PredictedTre(benchmark::State& st) {
  const Scene s = scene(static_cast<int>(st.range(0)));
  for (auto _ : st) benchmark::DoNotOptimize(reg::predicted_tre_mm(s.ct, s.targets[0].position_mm, 0.5));
}

void write_report(const lapnav::bench::Timings& t, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return;
  std::fprintf(f, "benchmark,cpu_us,baseline,baseline_us,ratio\n");
  std::printf("\n%-32s %10s %12s\n", "", "cpu us", "x umeyama");
  for (const auto& [name, timing] : t) {
    if (name.rfind("BM_UmeyamaBaseline", 0) == 0) continue;
    const std::string base = "BM_UmeyamaBaseline" + name.substr(name.rfind('/'));
    if (!t.count(base)) continue;
    const double us = timing.cpu_ns / 1e3, base_us = t.at(base).cpu_ns / 1e3;
    std::fprintf(f, "%s,%.3f,%s,%.3f,%.2f\n", name.c_str(), us, base.c_str(), base_us, us / base_us);
    std::printf("%-32s %10.3f %12.2f\n", name.c_str(), us, us / base_us);
  }
  std::fclose(f);
}

}  // namespace

BENCHMARK(BM_UmeyamaBaseline)->Arg(4)->Arg(8)->Arg(16);
BENCHMARK(BM_RigidFit)->Arg(4)->Arg(8)->Arg(16);
BENCHMARK(BM_RegisterFiducials)->Arg(4)->Arg(8)->Arg(16);
BENCHMARK(BM_PredictedTre)->Arg(4)->Arg(8)->Arg(16);

int main(int argc, char** argv) {
  return lapnav::bench::run_benchmarks(argc, argv, "registration_cost.csv", write_report);
}
