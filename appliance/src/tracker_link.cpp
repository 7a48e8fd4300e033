#include "lapnav/appliance/tracker_link.hpp"

#include <spdlog/spdlog.h>

#include <vector>

#include "lapnav/appliance/tracker_config.hpp"
#include "lapnav/emtracker/aurora_tracker.hpp"
#include "lapnav/emtracker/bird_tracker.hpp"
#include "lapnav/hal/usb_discovery.hpp"
#include "lapnav/igtl/igtl_tracker.hpp"

namespace lapnav::appliance {
namespace {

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

}  // namespace

core::Result<TrackerLink> open_tracker_link(const TrackerLinkOptions& o) {
  if (o.port.starts_with("igtl://")) {  // a tracker an OpenIGTLink server serves: no serial port
    auto config = igtl::parse_igtl_uri(o.port);
    if (!config) return core::invalid("--port " + config.error().message);
    if (!o.tracker.empty()) return core::invalid("--port igtl:// is an OpenIGTLink server's; --tracker does not apply");
    TrackerLink link;
    link.tracker = std::make_unique<igtl::IgtlTracker>(config.value(), *o.clock);
    link.schedule = {hal::kNsPerMs, hal::kNsPerMs};  // each read waits for bytes itself
    return link;
  }
  auto uri = parse_device_uri(o.port);
  if (!uri) return uri.error();
  const DeviceUri& dev = uri.value();
  const std::string kind = !o.tracker.empty() ? o.tracker : dev.sim_protocol.empty() ? "aurora" : dev.sim_protocol;
  if (!dev.sim_protocol.empty() && dev.sim_protocol != kind)
    return core::invalid("--port sim:" + dev.sim_protocol + " cannot be driven with --tracker " + kind);
  TrackerLink link;
  std::string port_path = dev.path;
  if (dev.kind == DeviceUri::Kind::automatic) {
    std::string why;
    auto p = find_port(why);
    if (!p) return core::invalid(why);
    port_path = *p;
    spdlog::info("using {}", port_path);
  } else if (dev.kind == DeviceUri::Kind::simulated) {
    auto s = SimulatedTracker::start(dev, *o.clock, o.motion, o.jitter);
    if (!s) return s.error();
    link.simulated = std::move(s.value());
    port_path = link.simulated->path();
  }
  const std::optional<int> baud = o.baud ? o.baud : dev.baud;
  const hal::Clock& clock = *o.clock;
  link.port = std::make_unique<hal::PosixSerialPort>(port_path, clock);
  if (o.recorder) link.recorded_port = std::make_unique<record::RecordingSerialPort>(*link.port, *o.recorder, clock);
  hal::SerialPort& port = link.recorded_port ? *link.recorded_port : static_cast<hal::SerialPort&>(*link.port);
  if (kind == "aurora") {
    emtracker::AuroraConfig cfg;
    if (!o.config.empty()) {
      if (auto s = load_aurora_config(o.config, cfg); !s) return s.error();
    }
    if (baud) cfg.baud = *baud;
    auto aurora = std::make_unique<emtracker::AuroraTracker>(port, clock, cfg);
    link.schedule = aurora->poll_schedule();
    link.tracker = std::move(aurora);
  } else {
    emtracker::BirdConfig cfg;
    if (!o.config.empty()) {
      if (auto s = load_bird_config(o.config, cfg); !s) return s.error();
    }
    if (baud) cfg.baud = *baud;
    if (o.birds) {
      cfg.birds = *o.birds;
    } else if (dev.kind == DeviceUri::Kind::simulated && dev.tools > 0) {
      cfg.birds = dev.tools;  // a simulated flock: track every bird in it
    }
    link.tracker = std::make_unique<emtracker::BirdTracker>(port, clock, cfg);
    // Drain the stream often; records carry their own timing, and a stream has no repeats.
    link.schedule = {5 * hal::kNsPerMs, 5 * hal::kNsPerMs};
  }
  return link;
}

void print_link_counters(const emtracker::LinkCounters& c) {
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

}  // namespace lapnav::appliance
