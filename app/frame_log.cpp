#include "frame_log.hpp"

#include <pthread.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>

namespace lapnav::app {
namespace {

constexpr const char* kHeader =
    "t_s,t_composed_ns,t_capture_ns,sequence,video,shown,reason,layers,pose_age_ms,sensor_x_mm,sensor_y_mm,sensor_z_mm,"
    "error_px,error_mm,max_error_px,tracker_px,timing_px,calibration_px\n";

std::string layer_names(std::uint8_t layers) {
  std::string s;
  for (auto [bit, name] : {std::pair{1, "volume"}, std::pair{2, "labels"}, std::pair{4, "tools"}})
    if (layers & bit) s.append(s.empty() ? "" : "+").append(name);
  return s;
}

core::Error write_failed(const std::string& path) {
  return core::Error{core::ErrorKind::invalid_argument, path + ": writing the frame log failed (" + std::strerror(errno) + ")"};
}

}  // namespace

core::Result<std::unique_ptr<FrameLog>> FrameLog::open(const std::string& path, std::int64_t started_ns) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return core::Error{core::ErrorKind::invalid_argument, path + ": cannot write the frame log (" + std::strerror(errno) + ")"};
  // Rows reach the file only at a flush, each batch in one write: a unit killed between two
  // flushes leaves whole rows behind.
  std::setvbuf(f, nullptr, _IOFBF, std::size_t{1} << 20);
  if (std::fputs(kHeader, f) < 0 || std::fflush(f) != 0) {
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
  char c[10][32];
  const auto cell = [&c](int k, double v) {
    if (std::isfinite(v)) std::snprintf(c[k], sizeof c[k], "%.4f", v);
    else c[k][0] = '\0';
    return c[k];
  };
  FrameRecord r;
  for (bool last = false; !last;) {
    last = stop_.load(std::memory_order_acquire);  // once stopped: one more pass takes the rest
    while (queue_.pop(r))
      if (std::fprintf(file_, "%.6f,%lld,%lld,%u,%d,%d,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s\n",
                       static_cast<double>(r.t_composed_ns - started_ns_) / 1e9, static_cast<long long>(r.t_composed_ns),
                       static_cast<long long>(r.t_capture_ns), r.sequence, r.video ? 1 : 0, r.reason == core::HideReason::none ? 1 : 0,
                       std::string(core::name(r.reason)).c_str(), layer_names(r.layers).c_str(), cell(0, r.pose_age_ms), cell(1, r.sensor_mm[0]),
                       cell(2, r.sensor_mm[1]), cell(3, r.sensor_mm[2]), cell(4, r.error_px), cell(5, r.error_mm), cell(6, r.max_error_px),
                       cell(7, r.tracker_px), cell(8, r.timing_px), cell(9, r.calibration_px)) < 0 &&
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
  if (!write_error_.empty()) return core::Error{core::ErrorKind::invalid_argument, write_error_};
  return {};
}

core::Result<std::vector<LoggedError>> read_logged_errors(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  if (!in || !std::getline(in, line) || line + "\n" != kHeader) return core::Error{core::ErrorKind::invalid_argument, path + ": not a frame log"};
  std::vector<LoggedError> rows;
  std::vector<std::string> cells;
  for (long number = 2; std::getline(in, line); ++number) {
    cells.clear();
    std::stringstream s(line);
    for (std::string cell; std::getline(s, cell, ',');) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    if (cells.size() != 18) return core::Error{core::ErrorKind::invalid_argument, path + ":" + std::to_string(number) + ": not a frame log row"};
    const auto value = [](const std::string& cell) { return cell.empty() ? NAN : std::strtod(cell.c_str(), nullptr); };
    rows.push_back({value(cells[0]), cells[5] == "1", value(cells[12]), value(cells[14])});
  }
  return rows;
}

}  // namespace lapnav::app
