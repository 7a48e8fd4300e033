#include "lapnav/appliance/session_replay.hpp"

#include <unistd.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>

#include "lapnav/appliance/run_recording.hpp"
#include "lapnav/camera/v4l2_capture.hpp"
#include "lapnav/io/mcap.hpp"
#include "lapnav/record/recording_info.hpp"
#include "lapnav/record/recording_serial_port.hpp"
#include "lapnav/record/video_messages.hpp"

namespace lapnav::appliance {
namespace {

// How many frames the feeder reads ahead of the card.
constexpr std::size_t kFramesAhead = 8;

// The first pass: the line's events, the frames' times, the video's mode, the screens.
class Collect final : public io::McapVisitor {
 public:
  void channel(const io::McapChannel& c) override {
    if (!record::is_video_topic(c.topic) || !video_topic.empty()) return;
    video_topic = c.topic;
    mode = record::video_channel_mode(c);
  }
  void message(const io::McapChannel& c, const io::McapMessage& m) override {
    const auto t = static_cast<std::int64_t>(m.log_time);
    if (c.topic == record::kSerialTxTopic) {
      serial.wrote(t, m.data);
    } else if (c.topic == record::kSerialRxTopic) {
      serial.read(t, m.data);
    } else if (c.topic == record::kSerialEventsTopic) {
      const auto j = nlohmann::json::parse(m.data.begin(), m.data.end(), nullptr, false);
      if (j.is_object() && j.contains("event") && j["event"].is_string())
        serial.event(t, j["event"].get<std::string>(), j.contains("error"));
    } else if (c.topic == video_topic) {
      frames.push_back({m.sequence, t, static_cast<std::int64_t>(m.publish_time)});
    } else if (c.topic == kFrameLogTopic) {
      ++screens;
    } else if (c.topic == kEventsTopic) {
      const auto j = nlohmann::json::parse(m.data.begin(), m.data.end(), nullptr, false);
      if (!j.is_object() || j.value("event", "") != "control") return;
      for (std::size_t a = 0; a < core::kControlActions; ++a)
        if (j.value("action", "") == core::name(static_cast<core::ControlAction>(a))) presses.push_back({t, a});
    }
  }

  sim::SerialEventsBuilder serial;
  std::string video_topic;
  core::Result<camera::Negotiated> mode = core::invalid("no video channel");
  std::vector<sim::ScheduledFrame> frames;  // on the recording's clock
  std::vector<ControlPress> presses;
  std::size_t screens = 0;
};

}  // namespace

// The second pass, on a thread of its own: each frame's pixels, a few ahead of the card.
class SessionReplay::Feeder final : public io::McapVisitor {
 public:
  explicit Feeder(SessionReplay& r) : r_(r) {}
  void schema(const io::McapSchema& s) override { schemas_[s.id] = s.name; }
  void message(const io::McapChannel& c, const io::McapMessage& m) override {
    if (!record::is_video_topic(c.topic)) return;
    auto f = record::decode_video_message(schemas_[c.schema_id], c, m);
    if (!f) return;  // the card's painter counts it missing
    Pixels p{f.value().sequence, f.value().t_capture_ns, {f.value().data.begin(), f.value().data.end()}};
    std::unique_lock lock(r_.mutex_);
    r_.changed_.wait(lock, [&] { return r_.ahead_.size() < kFramesAhead || r_.stop_.load(); });
    r_.ahead_.push_back(std::move(p));
    r_.changed_.notify_all();
  }
  bool finished() const override { return r_.stop_.load(); }

 private:
  SessionReplay& r_;
  std::map<std::uint16_t, std::string> schemas_;
};

core::Result<std::unique_ptr<SessionReplay>> SessionReplay::open(const std::string& dir, const SceneConfig& scene) {
  const std::string file = record::recording_file(dir);
  const auto refuse = [&](const std::string& why) { return core::invalid("--replay " + dir + ": " + why); };
  if (!std::filesystem::is_regular_file(file)) return refuse("no recording there (no " + file + ")");
  Collect c;
  auto read = io::read_mcap(file, c);
  if (!read) return refuse(read.error().message);
  if (!c.serial.any_written()) return refuse("the recording holds no tracker bytes to drive the tracker's driver with");
  if (c.frames.empty()) return refuse("the recording holds no video frames");
  if (!c.mode) return refuse(c.mode.error().message);
  const camera::Negotiated& mode = c.mode.value();
  const std::string recorded =
      camera::fourcc_name(mode.fourcc) + " " + std::to_string(mode.width) + "x" + std::to_string(mode.height);
  const std::string wanted =
      scene.video_format + " " + std::to_string(scene.width) + "x" + std::to_string(scene.height);
  if (recorded != wanted)
    return refuse("its video is " + recorded + " and the scene's " + wanted +
                  "; replay it with the scene it was recorded with");
  auto r = std::unique_ptr<SessionReplay>(new SessionReplay);
  r->file_ = file;
  r->serial_ = c.serial.take();
  r->schedule_ = std::move(c.frames);
  r->screens_ = c.screens;
  r->presses_ = std::move(c.presses);
  r->mode_ = mode;
  return r;
}

SessionReplay::~SessionReplay() { stop_threads(); }

void SessionReplay::stop_threads() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  if (tracker_thread_.joinable()) tracker_thread_.join();
  if (feeder_thread_.joinable()) feeder_thread_.join();
}

core::Result<std::string> SessionReplay::start_tracker(const hal::Clock& clock) {
  const std::string link =
      (std::filesystem::temp_directory_path() / ("lapnav-replay-" + std::to_string(getpid()))).string();
  tracker_ = std::make_unique<sim::SerialReplay>(clock, serial_, link);
  if (auto ec = tracker_->open())
    return core::Error{core::ErrorKind::port_io, "cannot create the replayed tracker's pty: " + ec.message()};
  tracker_thread_ = hal::thread_on_clock(clock, [this] { tracker_->run(stop_); });
  return tracker_->port_path();
}

std::string SessionReplay::tracker_diverged(std::int64_t before_ns) const {
  if (!tracker_) return {};
  std::int64_t t = 0;
  std::string why = tracker_->diverged(&t);
  return t < before_ns ? why : std::string();
}

void SessionReplay::press_controls(ControlsShared& shared, std::int64_t now_ns) {
  const auto offset = tracker_ ? tracker_->offset_ns() : std::nullopt;
  for (; offset && next_press_ < presses_.size() && presses_[next_press_].t_ns + *offset <= now_ns; ++next_press_)
    shared.fired[presses_[next_press_].action].fetch_add(1, std::memory_order_relaxed);
}

std::optional<sim::ScheduledFrame> SessionReplay::scheduled(std::size_t index) const {
  const auto offset = tracker_ ? tracker_->offset_ns() : std::nullopt;
  if (!offset || index >= schedule_.size()) return std::nullopt;
  const sim::ScheduledFrame& f = schedule_[index];
  return sim::ScheduledFrame{f.sequence, f.t_ns + *offset, f.deliver_ns + *offset};
}

std::size_t SessionReplay::paint(std::span<std::uint8_t> image, std::uint32_t sequence, std::int64_t t_ns) {
  const auto offset = tracker_ ? tracker_->offset_ns() : std::nullopt;
  if (!offset) return 0;  // the card priming its buffers, before any frame is due
  const std::int64_t t_recorded = t_ns - *offset;
  std::unique_lock lock(mutex_);
  for (;;) {
    changed_.wait(lock, [&] { return !ahead_.empty() || fed_all_ || stop_.load(); });
    if (ahead_.empty()) break;
    Pixels p = std::move(ahead_.front());
    ahead_.pop_front();
    changed_.notify_all();
    if (p.sequence != sequence || p.t_capture_ns != t_recorded) continue;  // a frame the card lost
    const std::size_t n = std::min(image.size(), p.bytes.size());
    std::memcpy(image.data(), p.bytes.data(), n);
    return n;
  }
  ++missing_;
  return 0;
}

VideoSource SessionReplay::open_video(const hal::Clock& clock) {
  feeder_thread_ = std::thread([this] {
    Feeder feeder(*this);
    (void)io::read_mcap(file_, feeder);  // damage was reported by the first pass
    std::lock_guard lock(mutex_);
    fed_all_ = true;
    changed_.notify_all();
  });
  sim::SimCaptureConfig cfg;
  cfg.formats = {mode_.fourcc};
  cfg.modes = {{mode_.width, mode_.height, V4L2_FIELD_NONE, {static_cast<int>(std::lround(mode_.fps))}}};
  cfg.timestamp_jitter_us = 0;
  cfg.schedule = [this](std::size_t index) { return scheduled(index); };
  sim::FramePainter painter = [this](std::span<std::uint8_t> image, const v4l2_pix_format&, std::uint32_t sequence,
                                     std::int64_t t_ns) { return paint(image, sequence, t_ns); };
  VideoSource v;
  v.device = std::make_unique<sim::SimCaptureCard>(clock, cfg, std::move(painter));
  v.capture = std::make_unique<camera::V4l2Capture>(*v.device, clock, "replay:" + file_);
  return v;
}

}  // namespace lapnav::appliance
