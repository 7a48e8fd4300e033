#include "lapnav/sim/serial_replay.hpp"

#include <algorithm>
#include <array>
#include <cstdio>

namespace lapnav::sim {
namespace {

// How long the device sleeps at most before it looks at `stop` again.
constexpr std::int64_t kStopCheckNs = 20 * hal::kNsPerMs;

// A few bytes as text a person can read: printable as they are, others as \xNN.
std::string shown(std::span<const std::uint8_t> bytes) {
  std::string s;
  for (std::size_t i = 0; i < bytes.size() && i < 24; ++i) {
    const std::uint8_t b = bytes[i];
    if (b >= 0x20 && b < 0x7f) {
      s += static_cast<char>(b);
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", b);
      s += hex;
    }
  }
  return bytes.size() > 24 ? s + "..." : s;
}

}  // namespace

SerialReplay::SerialReplay(const hal::Clock& clock, std::vector<RecordedSerialEvent> events, std::string link)
    : clock_(clock), events_(std::move(events)), link_(std::move(link)), pty_(clock) {}

std::error_code SerialReplay::open() { return pty_.open(link_); }

std::optional<std::int64_t> SerialReplay::offset_ns() const {
  if (!anchored_.load(std::memory_order_acquire)) return std::nullopt;
  return offset_ns_.load(std::memory_order_relaxed);
}

std::string SerialReplay::diverged(std::int64_t* t_ns) const {
  std::lock_guard lock(mutex_);
  if (t_ns) *t_ns = diverged_ns_;
  return diverged_;
}

void SerialReplay::anchor(std::int64_t recorded_t_ns) {
  if (anchored_.load(std::memory_order_relaxed)) return;
  // Video timestamps are whole microseconds (struct timeval): an offset of whole microseconds
  // moves them without rounding.
  const std::int64_t d = clock_.now_ns() - recorded_t_ns;
  offset_ns_.store(d - d % 1000, std::memory_order_relaxed);
  anchored_.store(true, std::memory_order_release);
}

bool SerialReplay::wait_for(std::int64_t recorded_t_ns, const std::atomic<bool>& stop) {
  anchor(recorded_t_ns);  // a recording whose line starts with the device's bytes
  const std::int64_t due = recorded_t_ns + offset_ns_.load(std::memory_order_relaxed);
  while (!stop.load(std::memory_order_relaxed)) {
    const std::int64_t now = clock_.now_ns();
    if (now >= due) return true;
    clock_.sleep_until_ns(std::min(due, now + kStopCheckNs));
  }
  return false;
}

bool SerialReplay::expect(const RecordedSerialEvent& e, const std::atomic<bool>& stop) {
  std::array<std::uint8_t, 4096> buf{};
  while (pending_.size() < e.bytes.size()) {
    if (stop.load(std::memory_order_relaxed)) return false;
    if (!pty_.is_open()) {  // a recording that has the driver write while its line was lost
      clock_.sleep_for_ns(kStopCheckNs);
      continue;
    }
    const auto r = pty_.read(buf, std::chrono::milliseconds(kStopCheckNs / hal::kNsPerMs));
    pending_.insert(pending_.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(r.bytes));
  }
  anchor(e.t_ns);
  const auto n = static_cast<std::ptrdiff_t>(e.bytes.size());
  if (!std::equal(e.bytes.begin(), e.bytes.end(), pending_.begin())) {
    std::lock_guard lock(mutex_);
    diverged_ns_ = clock_.now_ns();
    char when[48];
    std::snprintf(when, sizeof when, "%.3f", static_cast<double>(e.t_ns - events_.front().t_ns) / hal::kNsPerS);
    diverged_ = "the driver wrote '" + shown({pending_.data(), e.bytes.size()}) + "' where the recording has '" +
                shown(e.bytes) + "', " + when + " s into the recorded line";
    return false;
  }
  pending_.erase(pending_.begin(), pending_.begin() + n);
  return true;
}

void SerialReplay::run(const std::atomic<bool>& stop) {
  using Kind = RecordedSerialEvent::Kind;
  for (const RecordedSerialEvent& e : events_) {
    if (e.kind == Kind::host_wrote) {
      if (!expect(e, stop)) break;
    } else {
      if (!wait_for(e.t_ns, stop)) return;
      if (e.kind == Kind::host_read) {
        (void)pty_.write(e.bytes);
      } else if (e.kind == Kind::line_lost) {
        pty_.close();
      } else if (auto ec = pty_.open(link_)) {
        std::lock_guard lock(mutex_);
        diverged_ns_ = clock_.now_ns();
        diverged_ = "cannot re-create the replayed line's pty: " + ec.message();
        return;
      }
    }
    played_.fetch_add(1, std::memory_order_relaxed);
  }
  // At the recording's end, or once the driver strayed from it: listen, answer nothing.
  std::array<std::uint8_t, 4096> buf{};
  while (!stop.load(std::memory_order_relaxed))
    if (pty_.is_open()) {
      (void)pty_.read(buf, std::chrono::milliseconds(kStopCheckNs / hal::kNsPerMs));
    } else {
      clock_.sleep_for_ns(kStopCheckNs);
    }
}

void SerialEventsBuilder::wrote(std::int64_t t_ns, std::span<const std::uint8_t> bytes) {
  wrote_ = true;
  events_.push_back({RecordedSerialEvent::Kind::host_wrote, t_ns, {bytes.begin(), bytes.end()}});
}

void SerialEventsBuilder::read(std::int64_t t_ns, std::span<const std::uint8_t> bytes) {
  events_.push_back({RecordedSerialEvent::Kind::host_read, t_ns, {bytes.begin(), bytes.end()}});
}

void SerialEventsBuilder::event(std::int64_t t_ns, const std::string& what, bool failed) {
  if (!lost_ && failed && (what == "read_error" || what == "write_error")) {
    lost_ = true;
    last_try_ns_ = t_ns;
    events_.push_back({RecordedSerialEvent::Kind::line_lost, t_ns, {}});
  } else if (lost_ && (what == "close" || (what == "open" && failed))) {
    last_try_ns_ = t_ns;
  } else if (lost_ && what == "open") {
    lost_ = false;
    events_.push_back({RecordedSerialEvent::Kind::line_back, last_try_ns_ + 1, {}});
  }
}

}  // namespace lapnav::sim
