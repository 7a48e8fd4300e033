// The session recorder's cost and throughput (docs/recording.md), each against a baseline run
// in the same process:
// - write throughput, frames queued as fast as the recorder takes them, against `dd` writing
//   the same number of bytes with fdatasync to the same file system;
// - at 768x576 YUYV 25 fps and 1920x1080 YUYV 60 fps, raw and zstd, frames fed at their rate:
//   the CPU the real-time thread spends per frame (against one memcpy of the frame, the floor of
//   any copy), the whole process's CPU per frame, frames dropped, the file's size against the
//   raw frames', and the resident memory's growth over the run.
// The frames are the real laparoscope's calibration views (../shared/data, converted to YUYV),
// or the simulated card's test pattern where that data set is absent (then zstd's ratio means
// little: the pattern is flat colour). Writes build/reports/recorder_throughput.csv and
// recorder_cost.csv.
#include <linux/videodev2.h>
#include <sys/resource.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "lapnav/record/session_recorder.hpp"
#include "lapnav/record/video_messages.hpp"
#include "lapnav/sim/sim_capture_card.hpp"
#include "lapnav/sim/test_pattern.hpp"

using namespace lapnav;
namespace fs = std::filesystem;

namespace {

const fs::path kDir = "build/bench_recorder";

double thread_cpu_us() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e6 + static_cast<double>(t.tv_nsec) / 1e3;
}
double process_cpu_us() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  auto us = [](const timeval& v) { return static_cast<double>(v.tv_sec) * 1e6 + static_cast<double>(v.tv_usec); };
  return us(u.ru_utime) + us(u.ru_stime);
}
double rss_mb() {
  std::ifstream f("/proc/self/statm");
  long pages = 0, resident = 0;
  f >> pages >> resident;
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1 << 20);
}
double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

// BT.601 limited range, as the capture card's YUYV.
std::vector<std::uint8_t> to_yuyv(const cv::Mat& bgr) {
  std::vector<std::uint8_t> out(static_cast<std::size_t>(bgr.cols) * bgr.rows * 2);
  for (int y = 0; y < bgr.rows; ++y) {
    for (int x = 0; x < bgr.cols; x += 2) {
      const auto* p = bgr.ptr<cv::Vec3b>(y) + x;
      auto luma = [](const cv::Vec3b& c) { return 16 + (66 * c[2] + 129 * c[1] + 25 * c[0] + 128) / 256; };
      const int b = (p[0][0] + p[1][0]) / 2, g = (p[0][1] + p[1][1]) / 2, r = (p[0][2] + p[1][2]) / 2;
      auto* o = &out[(static_cast<std::size_t>(y) * bgr.cols + x) * 2];
      o[0] = static_cast<std::uint8_t>(luma(p[0]));
      o[1] = static_cast<std::uint8_t>(128 + (-38 * r - 74 * g + 112 * b + 128) / 256);
      o[2] = static_cast<std::uint8_t>(luma(p[1]));
      o[3] = static_cast<std::uint8_t>(128 + (112 * r - 94 * g - 18 * b + 128) / 256);
    }
  }
  return out;
}

struct Content {
  std::vector<std::vector<std::uint8_t>> frames;
  std::string source;
};

Content frames_of(std::uint32_t w, std::uint32_t h) {
  Content c;
  const fs::path views = fs::path(LAPNAV_SHARED_DATA) / "calibration/ucl_laparoscope_chessboard_14x10/left";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(views, ec)) {
    if (e.path().extension() != ".png") continue;
    cv::Mat img = cv::imread(e.path().string(), cv::IMREAD_COLOR), sized;
    if (img.empty()) continue;
    cv::resize(img, sized, cv::Size(static_cast<int>(w), static_cast<int>(h)), 0, 0, cv::INTER_AREA);
    c.frames.push_back(to_yuyv(sized));
  }
  c.source = "laparoscope views";
  if (!c.frames.empty()) return c;
  v4l2_pix_format f{};
  f.pixelformat = V4L2_PIX_FMT_YUYV, f.width = w, f.height = h;
  sim::pixel_layout(f.pixelformat, w, h, f.bytesperline, f.sizeimage);
  for (std::uint32_t s = 0; s < 8; ++s) {
    c.frames.emplace_back(f.sizeimage);
    sim::test_pattern_painter()(c.frames.back(), f, s, s * 40'000'000ll);
  }
  c.source = "test pattern";
  return c;
}

camera::Frame frame(const std::vector<std::uint8_t>& data, std::uint32_t w, std::uint32_t h, std::uint32_t seq,
                    std::int64_t t) {
  camera::Frame f{.t_capture_ns = t, .t_dequeued_ns = t + 1'000'000, .sequence = seq};
  f.fourcc = V4L2_PIX_FMT_YUYV, f.width = w, f.height = h, f.bytesperline = 2 * w;
  f.data = data;
  return f;
}

std::unique_ptr<record::SessionRecorder> start(const std::string& name, io::McapCompression compression) {
  fs::remove_all(kDir / name);
  auto r = record::SessionRecorder::start((kDir / name).string(), {.compression = compression}, "bench_recorder");
  if (!r) {
    std::fprintf(stderr, "bench_recorder: %s\n", r.error().message.c_str());
    std::exit(1);
  }
  return std::move(r.value());
}

// Frames at 1080p, queued as fast as the recorder takes them (waiting when its queue is full):
// MB/s from the first frame to the file closed and synced.
double recorder_mb_s(const Content& c, std::size_t total_bytes) {
  auto rec = start("throughput", io::McapCompression::none);
  const camera::Negotiated mode{
      .fourcc = V4L2_PIX_FMT_YUYV, .width = 1920, .height = 1080, .bytesperline = 3840, .sizeimage = 1920 * 1080 * 2};
  const auto ch = record::video_channel(*rec, mode);
  const double t0 = now_s();
  std::size_t sent = 0;
  for (std::uint32_t s = 0; sent < total_bytes; ++s) {
    const auto f = frame(c.frames[s % c.frames.size()], 1920, 1080, s, s);
    while (!record::record_frame(*rec, ch, f)) std::this_thread::sleep_for(std::chrono::microseconds(200));
    sent += f.data.size();
  }
  (void)rec->stop();
  const double mb = static_cast<double>(rec->counters().file_bytes) / (1 << 20);
  return mb / (now_s() - t0);
}

double dd_mb_s(std::size_t total_bytes) {
  const std::string out = (kDir / "dd.bin").string();
  const std::string cmd =
      "dd if=/dev/zero of=" + out + " bs=4M count=" + std::to_string(total_bytes >> 22) + " conv=fdatasync status=none";
  const double t0 = now_s();
  if (std::system(cmd.c_str()) != 0) return 0;
  const double s = now_s() - t0;
  fs::remove(out);
  return static_cast<double>(total_bytes >> 20) / s;
}

struct Cost {
  std::string config;
  std::uint64_t frames = 0, dropped = 0;
  double producer_us = 0, memcpy_us = 0, process_us = 0, mb_s = 0, size_ratio = 0, rss_growth_mb = 0;
};

Cost run_at_rate(const Content& c, std::uint32_t w, std::uint32_t h, double fps, io::McapCompression compression,
                 double seconds) {
  Cost k;
  k.config = std::to_string(w) + "x" + std::to_string(h) + "@" + std::to_string(static_cast<int>(fps)) +
             (compression == io::McapCompression::zstd ? " zstd" : " raw");
  auto rec = start("rate", compression);
  const camera::Negotiated mode{
      .fourcc = V4L2_PIX_FMT_YUYV, .width = w, .height = h, .bytesperline = 2 * w, .sizeimage = 2 * w * h};
  const auto ch = record::video_channel(*rec, mode);
  std::vector<std::uint8_t> copy(c.frames[0].size());
  const auto n = static_cast<std::uint32_t>(seconds * fps);
  const auto period = std::chrono::duration<double>(1 / fps);
  const double rss0 = rss_mb(), cpu0 = process_cpu_us();
  double producer = 0, copying = 0;
  auto next = std::chrono::steady_clock::now();
  for (std::uint32_t s = 0; s < n; ++s) {
    std::this_thread::sleep_until(next);
    next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
    const auto& data = c.frames[s % c.frames.size()];
    const double a = thread_cpu_us();
    if (!record::record_frame(*rec, ch, frame(data, w, h, s, static_cast<std::int64_t>(s * 1e9 / fps)))) ++k.dropped;
    const double b = thread_cpu_us();
    std::memcpy(copy.data(), data.data(), data.size());
    const double d = thread_cpu_us();
    producer += b - a;
    copying += d - b;
  }
  (void)rec->stop();
  k.frames = n;
  k.producer_us = producer / n;
  k.memcpy_us = copying / n;
  k.process_us = (process_cpu_us() - cpu0) / n;
  k.mb_s = static_cast<double>(rec->counters().file_bytes) / (1 << 20) / seconds;
  k.size_ratio = static_cast<double>(rec->counters().file_bytes) / (static_cast<double>(n) * c.frames[0].size());
  k.rss_growth_mb = rss_mb() - rss0;
  return k;
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 10;
  fs::create_directories(kDir);
  fs::create_directories("build/reports");
  const auto hd = frames_of(1920, 1080), pal = frames_of(768, 576);
  std::printf("content: %s (%zu frames)\n", hd.source.c_str(), hd.frames.size());
  constexpr std::size_t kBytes = std::size_t{2} << 30;
  const double ours = recorder_mb_s(hd, kBytes), dd = dd_mb_s(kBytes);
  std::printf("write throughput: recorder %.0f MB/s, dd with fdatasync %.0f MB/s, ratio %.2f\n", ours, dd, ours / dd);
  if (std::FILE* f = std::fopen("build/reports/recorder_throughput.csv", "w")) {
    std::fprintf(f, "writer,bytes_mib,mb_s,baseline,baseline_mb_s,ratio\n");
    std::fprintf(f, "recorder 1920x1080 YUYV raw,%zu,%.0f,dd bs=4M conv=fdatasync,%.0f,%.2f\n", kBytes >> 20, ours, dd,
                 ours / dd);
    std::fclose(f);
  }
  std::vector<Cost> costs;
  for (auto compression : {io::McapCompression::none, io::McapCompression::zstd}) {
    costs.push_back(run_at_rate(pal, 768, 576, 25, compression, seconds));
    costs.push_back(run_at_rate(hd, 1920, 1080, 60, compression, seconds));
  }
  std::FILE* f = std::fopen("build/reports/recorder_cost.csv", "w");
  if (f)
    std::fprintf(f,
                 "config,frames,dropped,realtime_us_per_frame,memcpy_us,ratio,process_cpu_us_per_frame,written_mb_s,"
                 "size_vs_raw,rss_growth_mb\n");
  for (const auto& k : costs) {
    std::printf(
        "%-18s frames %llu dropped %llu rt %.0f us (memcpy %.0f, x%.2f) process %.0f us/frame %.0f MB/s size x%.3f rss "
        "+%.1f MB\n",
        k.config.c_str(), static_cast<unsigned long long>(k.frames), static_cast<unsigned long long>(k.dropped),
        k.producer_us, k.memcpy_us, k.producer_us / k.memcpy_us, k.process_us, k.mb_s, k.size_ratio, k.rss_growth_mb);
    if (f)
      std::fprintf(f, "%s,%llu,%llu,%.0f,%.0f,%.2f,%.0f,%.0f,%.3f,%.1f\n", k.config.c_str(),
                   static_cast<unsigned long long>(k.frames), static_cast<unsigned long long>(k.dropped), k.producer_us,
                   k.memcpy_us, k.producer_us / k.memcpy_us, k.process_us, k.mb_s, k.size_ratio, k.rss_growth_mb);
  }
  if (f) std::fclose(f);
  fs::remove_all(kDir);
  return 0;
}
