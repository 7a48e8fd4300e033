#include "lapnav/appliance/frame_log.hpp"

#include <pthread.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cstring>

#include "lapnav/io/csv_reader.hpp"

namespace lapnav::appliance {
namespace {

constexpr std::array<const char*, 21> kColumns = {
    "t_s",          "t_composed_ns", "t_capture_ns",   "sequence",        "video",
    "shown",        "reason",        "layers",         "pose_age_ms",     "sensor_x_mm",
    "sensor_y_mm",  "sensor_z_mm",   "error_px",       "error_mm",        "max_error_px",
    "tracker_px",   "timing_px",     "calibration_px", "sensor_noise_mm", "sensor_noise_deg",
    "noise_warning"};
enum Column : std::size_t { t_s = 0, shown = 5, error_px = 12, max_error_px = 14 };

std::string layer_names(std::uint8_t layers) {
  std::string s;
  for (auto [bit, name] : {std::pair{1, "volume"}, std::pair{2, "labels"}, std::pair{4, "tools"}})
    if (layers & bit) s.append(s.empty() ? "" : "+").append(name);
  return s;
}

core::Error write_failed(const std::string& path) {
  return core::invalid(path + ": writing the frame log failed (" + std::strerror(errno) + ")");
}

}  // namespace

core::Result<std::unique_ptr<FrameLog>> FrameLog::open(const std::string& path, std::int64_t started_ns) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return core::invalid(path + ": cannot write the frame log (" + std::strerror(errno) + ")");
  // Rows reach the file only at a flush, each batch in one write: a unit killed between two
  // flushes leaves whole rows behind.
  std::setvbuf(f, nullptr, _IOFBF, std::size_t{1} << 20);
  std::string header;
  for (const char* name : kColumns) header.append(header.empty() ? "" : ",").append(name);
  header += '\n';
  if (std::fputs(header.c_str(), f) < 0 || std::fflush(f) != 0) {
    const core::Error e = write_failed(path);
    std::fclose(f);
    return e;
  }
  return std::unique_ptr<FrameLog>(new FrameLog(f, path, started_ns));
}

FrameLog::FrameLog(std::FILE* file, std::string path, std::int64_t started_ns)
    : file_(file), path_(std::move(path)), started_ns_(started_ns), writer_([this] { write_rows(); }) {}

FrameLog::~FrameLog() { (void)close(); }

void FrameLog::write_rows() {
  pthread_setname_np(pthread_self(), "lapnav-framelog");
  char c[12][32];
  const auto cell = [&c](int k, double v) {
    if (std::isfinite(v))
      std::snprintf(c[k], sizeof c[k], "%.4f", v);
    else
      c[k][0] = '\0';
    return c[k];
  };
  FrameRecord r;
  for (bool last = false; !last;) {
    last = stop_.load(std::memory_order_acquire);  // once stopped: one more pass takes the rest
    while (queue_.pop(r))
      if (std::fprintf(file_, "%.6f,%lld,%lld,%u,%d,%d,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%d\n",
                       static_cast<double>(r.t_composed_ns - started_ns_) / 1e9,
                       static_cast<long long>(r.t_composed_ns), static_cast<long long>(r.t_capture_ns), r.sequence,
                       r.video ? 1 : 0, r.reason == core::HideReason::none ? 1 : 0,
                       std::string(core::name(r.reason)).c_str(), layer_names(r.layers).c_str(), cell(0, r.pose_age_ms),
                       cell(1, r.sensor_mm[0]), cell(2, r.sensor_mm[1]), cell(3, r.sensor_mm[2]), cell(4, r.error_px),
                       cell(5, r.error_mm), cell(6, r.max_error_px), cell(7, r.tracker_px), cell(8, r.timing_px),
                       cell(9, r.calibration_px), cell(10, r.sensor_noise_mm), cell(11, r.sensor_noise_deg),
                       r.noise_warning ? 1 : 0) < 0 &&
          write_error_.empty())
        write_error_ = write_failed(path_).message;
    if (std::fflush(file_) != 0 && write_error_.empty()) write_error_ = write_failed(path_).message;
    if (!last) (void)wake_.try_acquire_for(std::chrono::milliseconds(200));
  }
}

core::Status FrameLog::close() {
  if (!writer_.joinable()) return {};
  stop_.store(true, std::memory_order_release);
  wake_.release();
  writer_.join();
  if (std::fclose(file_) != 0 && write_error_.empty()) write_error_ = write_failed(path_).message;
  if (!write_error_.empty()) return core::invalid(write_error_);
  return {};
}

core::Result<std::vector<LoggedError>> read_logged_errors(const std::string& path) {
  return io::read_csv_rows<LoggedError>(
      path, {kColumns.begin(), kColumns.end()}, [](const io::CsvReader& row) -> core::Result<LoggedError> {
        LoggedError e;
        e.shown = row.field(shown) == "1";
        const std::array<std::pair<Column, double*>, 3> numbers{
            {{t_s, &e.t_s}, {error_px, &e.error_px}, {max_error_px, &e.max_error_px}}};
        for (auto [column, out] : numbers) {
          if (row.empty(column)) continue;  // not simulated, or no target in view
          auto v = row.number(column);
          if (!v) return v.error();
          *out = v.value();
        }
        return e;
      });
}

}  // namespace lapnav::appliance
