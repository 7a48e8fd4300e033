// lapnav track: stream tracker samples to stdout (DESIGN.md pose stream format).
#include <spdlog/spdlog.h>

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <memory>
#include <optional>
#include <thread>

#include "commands.hpp"
#include "lapnav/emtracker/aurora_tracker.hpp"
#include "lapnav/emtracker/bird_tracker.hpp"
#include "lapnav/emtracker/link_supervisor.hpp"
#include "lapnav/hal/posix_serial_port.hpp"
#include "lapnav/hal/usb_discovery.hpp"
#include "lapnav/io/pose_stream.hpp"
#include "lapnav/sim/aurora_emulator.hpp"
#include "lapnav/sim/bird_emulator.hpp"
#include "device_uri.hpp"
#include "tracker_config.hpp"

namespace lapnav::app {
namespace {

struct TrackOptions {
  std::string tracker;  // empty: the sim: protocol, else aurora
  std::string port;
  std::optional<int> baud;
  std::optional<long> frames;
  std::optional<double> duration_s;
  std::string format = "csv";
  std::string config;
  std::optional<int> birds;
};

int fail(const std::string& sentence) {
  std::fprintf(stderr, "lapnav track: %s\n", sentence.c_str());
  return 1;
}

// --port auto: the one USB-serial bridge that could be a tracker, or a clear refusal.
std::optional<std::string> find_port(std::string& why) {
  std::vector<hal::UsbSerialCandidate> found;
  if (hal::discover_tracker_ports(found)) {
    why = "--port auto: cannot enumerate USB devices (libusb failed to start); give --port PATH";
    return std::nullopt;
  }
  std::vector<hal::UsbSerialCandidate> usable;
  for (const auto& c : found)
    if (!c.tty_device.empty()) usable.push_back(c);
  if (usable.size() == 1) return usable.front().tty_device;
  why = usable.empty() ? "--port auto: no USB-serial adapter of a known tracker kind is connected; give --port PATH"
                       : "--port auto: several candidate ports, choose one with --port:";
  for (const auto& c : usable) why += " " + c.tty_device + " (" + c.what + ")";
  return std::nullopt;
}

// A sim: device: the emulator serves a pty from its own thread for as long as this lives.
// Its link keeps the path stable across a simulated cable pull.
class SimulatedDevice {
 public:
  static core::Result<std::unique_ptr<SimulatedDevice>> start(const DeviceUri& uri) {
    auto faults = sim::parse_fault_spec(uri.faults);
    if (!faults) return faults.error();
    auto d = std::unique_ptr<SimulatedDevice>(new SimulatedDevice);
    d->link_ = (std::filesystem::temp_directory_path() /
                ("lapnav-" + uri.sim_protocol + "-" + std::to_string(getpid()))).string();
    if (uri.sim_protocol == "aurora") {
      sim::AuroraEmulatorConfig cfg{.seed = uri.seed, .faults = faults.value(), .link = d->link_};
      if (uri.tools > 0) cfg.tools = uri.tools;
      d->emulator_ = std::make_unique<sim::AuroraEmulator>(hal::monotonic_clock(), cfg);
    } else {
      if (auto s = sim::check_bird_faults(faults.value()); !s) return s.error();
      sim::BirdEmulatorConfig cfg{.seed = uri.seed, .baud = uri.baud.value_or(115200), .faults = faults.value(), .link = d->link_};
      if (uri.tools > 0) cfg.birds = uri.tools;
      d->emulator_ = std::make_unique<sim::BirdEmulator>(hal::monotonic_clock(), cfg);
    }
    if (auto ec = d->emulator_->open())
      return core::Error{core::ErrorKind::port_io, "cannot create the simulated device's pty: " + ec.message()};
    d->thread_ = std::thread([dev = d.get()] { dev->emulator_->run(dev->stop_); });
    return d;
  }
  ~SimulatedDevice() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  const std::string& path() const { return link_; }

 private:
  SimulatedDevice() = default;
  std::unique_ptr<sim::SerialDeviceEmulator> emulator_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::string link_;
};

void print_counters(const emtracker::LinkCounters& c) {
  std::fprintf(stderr,
               "samples=%llu replies=%llu crc_errors=%llu malformed=%llu resyncs=%llu timeouts=%llu "
               "device_errors=%llu duplicates=%llu link_losses=%llu reconnects=%llu clock_suspect=%llu\n",
               static_cast<unsigned long long>(c.samples), static_cast<unsigned long long>(c.replies),
               static_cast<unsigned long long>(c.crc_errors), static_cast<unsigned long long>(c.malformed),
               static_cast<unsigned long long>(c.resyncs), static_cast<unsigned long long>(c.timeouts),
               static_cast<unsigned long long>(c.device_errors), static_cast<unsigned long long>(c.duplicates),
               static_cast<unsigned long long>(c.link_losses), static_cast<unsigned long long>(c.reconnects),
               static_cast<unsigned long long>(c.clock_suspect));
}

int run_track(const TrackOptions& o) {
  auto uri = parse_device_uri(o.port);
  if (!uri) return fail(uri.error().message);
  const DeviceUri& dev = uri.value();
  const std::string kind = !o.tracker.empty() ? o.tracker : dev.sim_protocol.empty() ? "aurora" : dev.sim_protocol;
  if (!dev.sim_protocol.empty() && dev.sim_protocol != kind)
    return fail("--port sim:" + dev.sim_protocol + " cannot be driven with --tracker " + kind);
  std::string port_path = dev.path;
  std::unique_ptr<SimulatedDevice> simulated;
  if (dev.kind == DeviceUri::Kind::automatic) {
    std::string why;
    auto p = find_port(why);
    if (!p) return fail(why);
    port_path = *p;
    spdlog::info("using {}", port_path);
  } else if (dev.kind == DeviceUri::Kind::simulated) {
    auto s = SimulatedDevice::start(dev);
    if (!s) return fail(s.error().message);
    simulated = std::move(s.value());
    port_path = simulated->path();
  }
  const std::optional<int> baud = o.baud ? o.baud : dev.baud;
  hal::PosixSerialPort port(port_path);
  const hal::Clock& clock = hal::monotonic_clock();
  std::unique_ptr<emtracker::Tracker> tracker;
  std::int64_t period_ns = 25 * hal::kNsPerMs;  // Aurora: 40 Hz
  if (kind == "aurora") {
    emtracker::AuroraConfig cfg;
    if (!o.config.empty()) {
      if (auto s = load_aurora_config(o.config, cfg); !s) return fail(s.error().message);
    }
    if (baud) cfg.baud = *baud;
    tracker = std::make_unique<emtracker::AuroraTracker>(port, clock, cfg);
  } else {
    emtracker::BirdConfig cfg;
    if (!o.config.empty()) {
      if (auto s = load_bird_config(o.config, cfg); !s) return fail(s.error().message);
    }
    if (baud) cfg.baud = *baud;
    if (o.birds) {
      cfg.birds = *o.birds;
    } else if (dev.kind == DeviceUri::Kind::simulated && dev.tools > 0) {
      cfg.birds = dev.tools;  // a simulated flock: track every bird in it
    }
    tracker = std::make_unique<emtracker::BirdTracker>(port, clock, cfg);
    period_ns = 5 * hal::kNsPerMs;  // drain the stream often; records carry their own timing
  }
  emtracker::LinkSupervisor sup(*tracker, clock);
  if (auto s = sup.connect(); !s) {
    print_counters(tracker->counters());
    return fail(s.error().message);
  }
  io::PoseStreamWriter out(stdout, o.format == "csv" ? io::PoseStreamFormat::csv : io::PoseStreamFormat::jsonl);
  out.write_header();
  std::array<core::ToolSample, emtracker::kMaxToolsPerFrame> buf;
  const std::int64_t start = clock.now_ns();
  const std::int64_t end = o.duration_s ? start + static_cast<std::int64_t>(*o.duration_s * hal::kNsPerS) : INT64_MAX;
  long frames = 0;
  std::int64_t next = start;
  while (!stop_requested() && clock.now_ns() < end && (!o.frames || frames < *o.frames)) {
    const std::size_t n = sup.poll(buf);
    for (std::size_t i = 0; i < n; ++i) out.write(buf[i]);
    if (n > 0) {
      ++frames;
      std::fflush(stdout);
    }
    // Keep the poll rate after a slow reconnect instead of catching up in a burst.
    next = std::max(next + period_ns, clock.now_ns());
    clock.sleep_until_ns(std::min(next, end));
  }
  const bool lost = sup.state() == emtracker::LinkSupervisor::State::reconnecting;
  sup.shutdown();
  print_counters(tracker->counters());
  if (lost) return fail("the run ended with the link down: " + sup.last_error().value_or(core::Error{}).message);
  return 0;
}

}  // namespace

Command add_track_command(CLI::App& app) {
  auto o = std::make_shared<TrackOptions>();
  CLI::App* cmd = app.add_subcommand("track", "stream tracker samples to stdout (CSV or JSON lines)");
  cmd->add_option("--tracker", o->tracker, "aurora or minibird (default: the sim: protocol, else aurora)")
      ->check(CLI::IsMember({"aurora", "minibird"}));
  cmd->add_option("--port", o->port,
                  "a path, auto (find the USB-serial adapter), serial:PATH?baud=N, pty:PATH, or "
                  "sim:aurora|minibird?tools=N&seed=S&faults=SPEC (an emulator in this process)")
      ->required();
  cmd->add_option("--baud", o->baud, "line rate (Aurora: negotiated with COMM; bird: its DIP switches)")
      ->check([](const std::string& v) {
        try {
          return hal::is_supported_baud(std::stoi(v)) ? std::string{} : "unsupported baud rate " + v;
        } catch (...) {
          return "not a baud rate: " + v;
        }
      });
  auto* frames = cmd->add_option("--frames", o->frames, "stop after N replies that carried samples (one line per tool each)")
                     ->check(CLI::PositiveNumber);
  cmd->add_option("--duration", o->duration_s, "stop after S seconds")->check(CLI::PositiveNumber)->excludes(frames);
  cmd->add_option("--format", o->format, "csv or jsonl")->check(CLI::IsMember({"csv", "jsonl"}));
  cmd->add_option("--config", o->config, "device file (config/trackers/*.yaml)")->check(CLI::ExistingFile);
  cmd->add_option("--birds", o->birds, "minibird: number of birds on the FBB")->check(CLI::Range(1, 14));
  return [o] { return run_track(*o); };
}

}  // namespace lapnav::app
