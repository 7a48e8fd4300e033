// Capture-path cost: CPU per frame from poll + DQBUF to a frame the renderer can
// use, and back (QBUF), through the V4L2 driver on the simulated card with a painter that
// does nothing (so the card's content costs nothing), against copying that frame once (what
// a copy on the capture path would add). And the reference RGB conversion per format, which
// is OpenCV's cvtColor itself: reported against a plain copy of the RGB result, the floor
// for any conversion. Writes build/reports/capture_cost.csv. Goal: under 0.3 ms of CPU per
// frame on the capture path at 1080p60, no copy.
#include <benchmark/benchmark.h>

#include "timing_reporter.hpp"

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <vector>

#include "lapnav/camera/convert.hpp"
#include "lapnav/camera/v4l2_capture.hpp"
#include "lapnav/sim/lockstep_clock.hpp"
#include "lapnav/sim/sim_capture_card.hpp"
#include "lapnav/sim/test_pattern.hpp"

namespace {
using namespace lapnav;

void BM_CapturePath(benchmark::State& st) {
  sim::LockstepClock clock;
  sim::SimCaptureConfig c;
  c.timestamp_jitter_us = 0;
  sim::SimCaptureCard card(
      clock, c,
      [](std::span<std::uint8_t> img, const v4l2_pix_format&, std::uint32_t, std::int64_t) { return img.size(); });
  camera::V4l2Capture cap(card, clock, "sim");
  (void)cap.open();
  (void)cap.configure({.fourcc = V4L2_PIX_FMT_YUYV,
                       .width = static_cast<std::uint32_t>(st.range(0)),
                       .height = static_cast<std::uint32_t>(st.range(1)),
                       .fps = 60});
  for (auto _ : st) {
    auto f = cap.next(100);
    benchmark::DoNotOptimize(f.value().data.data());
    (void)cap.release(f.value());
  }
  st.counters["dropped"] = static_cast<double>(cap.counters().dropped);
}

// Copying a width x height image of `bytes_per_pixel` once: the baseline of both reports.
void BM_CopyBaseline(benchmark::State& st, int bytes_per_pixel) {
  const auto n = static_cast<std::size_t>(st.range(0) * st.range(1) * bytes_per_pixel);
  std::vector<std::uint8_t> src(n, 7), dst(n);
  for (auto _ : st) {
    std::memcpy(dst.data(), src.data(), n);
    benchmark::DoNotOptimize(dst.data());
  }
}

void BM_ConvertToRgb(benchmark::State& st, std::uint32_t fourcc) {
  const auto w = static_cast<std::uint32_t>(st.range(0)), h = static_cast<std::uint32_t>(st.range(1));
  v4l2_pix_format f{};
  f.pixelformat = fourcc;
  f.width = w;
  f.height = h;
  sim::pixel_layout(fourcc, w, h, f.bytesperline, f.sizeimage);
  std::vector<std::uint8_t> bytes(f.sizeimage), rgb(static_cast<std::size_t>(w) * h * 3);
  sim::test_pattern_painter()(bytes, f, 1, 1);
  camera::Frame fr;
  fr.fourcc = fourcc;
  fr.width = w;
  fr.height = h;
  fr.bytesperline = f.bytesperline;
  fr.data = bytes;
  for (auto _ : st) {
    (void)camera::convert_to_rgb(fr, rgb);
    benchmark::DoNotOptimize(rgb.data());
  }
}

void write_report(const lapnav::bench::Timings& t, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return;
  std::fprintf(f, "benchmark,cpu_us,baseline,baseline_us,ratio\n");
  std::printf("\n%-40s %10s %10s\n", "", "cpu us", "x baseline");
  for (const auto& [name, timing] : t) {
    if (name.find("Baseline") != std::string::npos) continue;
    const std::string size = name.substr(name.rfind('/', name.rfind('/') - 1));
    const std::string base =
        (name.rfind("BM_CapturePath", 0) == 0 ? "BM_CopyBaseline/yuyv" : "BM_CopyBaseline/rgb") + size;
    if (!t.count(base)) continue;
    const double us = timing.cpu_ns / 1e3, base_us = t.at(base).cpu_ns / 1e3;
    std::fprintf(f, "%s,%.2f,%s,%.2f,%.3f\n", name.c_str(), us, base.c_str(), base_us, us / base_us);
    std::printf("%-40s %10.2f %10.3f\n", name.c_str(), us, us / base_us);
  }
  std::fclose(f);
}
}  // namespace

BENCHMARK(BM_CapturePath)->Args({720, 576})->Args({1920, 1080});
BENCHMARK_CAPTURE(BM_CopyBaseline, yuyv, 2)->Args({720, 576})->Args({1920, 1080});
BENCHMARK_CAPTURE(BM_ConvertToRgb, YUYV, V4L2_PIX_FMT_YUYV)->Args({720, 576})->Args({1920, 1080});
BENCHMARK_CAPTURE(BM_ConvertToRgb, UYVY, V4L2_PIX_FMT_UYVY)->Args({720, 576})->Args({1920, 1080});
BENCHMARK_CAPTURE(BM_ConvertToRgb, NV12, V4L2_PIX_FMT_NV12)->Args({720, 576})->Args({1920, 1080});
BENCHMARK_CAPTURE(BM_ConvertToRgb, BGR24, V4L2_PIX_FMT_BGR24)->Args({720, 576})->Args({1920, 1080});
BENCHMARK_CAPTURE(BM_CopyBaseline, rgb, 3)->Args({720, 576})->Args({1920, 1080});

int main(int argc, char** argv) { return lapnav::bench::run_benchmarks(argc, argv, "capture_cost.csv", write_report); }
