#include "lapnav/appliance/run_controls.hpp"

#include <bit>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <system_error>

#include "lapnav/sim/sim_controls.hpp"

namespace lapnav::appliance {
namespace {

constexpr hal::ThreadSpec kControlsThread{"lapnav-controls", 0, -1};  // a person's press: no real-time need
constexpr std::size_t kMaxLightChanges = 1 << 16;

// What libgpiod's errno means when the unit asks for its chip and lines.
std::string gpio_failure(std::error_code e) {
  if (e == std::errc::invalid_argument)
    return "a line asked for is not on the chip, or more than 32 buttons or 32 LEDs";
  if (e == std::errc::device_or_resource_busy)
    return "the lines cannot be requested (" + e.message() + "; another program holds them?)";
  if (e == std::errc::no_such_device) return "no such GPIO chip";
  return "the chip or its lines cannot be opened (" + e.message() + ")";
}

}  // namespace

core::Result<std::unique_ptr<ControlsThread>> ControlsThread::start(const SceneConfig& scene, std::int64_t t0_ns,
                                                                    ControlsShared& shared, hal::RealtimeReport& report,
                                                                    const hal::Clock& clock) {
  std::unique_ptr<ControlsThread> t(new ControlsThread);
  t->shared_ = &shared;
  t->clock_ = &clock;
  const ControlsConfig& c = scene.controls;
  if (c.foot_switch) {
    const FootSwitchConfig& f = *c.foot_switch;
    if (f.device == "sim") {
      t->foot_ = std::make_unique<sim::SimFootSwitch>(clock, sim::parse_input_script(f.script).value(), t0_ns);
    } else {
      unsigned vendor = 0, product = 0;
      char tail = 0;
      if (std::sscanf(f.device.c_str(), "hid:%4x:%4x%c", &vendor, &product, &tail) != 2)
        return core::invalid(scene.path + ": controls.foot_switch.device '" + f.device +
                             "': expected sim or hid:VVVV:PPPP (hex ids)");
      char id[16];
      std::snprintf(id, sizeof id, "%04x:%04x", vendor, product);
      if (const auto e =
              hal::open_hid_input(static_cast<std::uint16_t>(vendor), static_cast<std::uint16_t>(product), t->foot_))
        return core::invalid("controls.foot_switch",
                             e == std::errc::not_supported
                                 ? std::string("hidapi cannot start (no hidraw support?)")
                                 : std::string("no HID device ") + id +
                                       " can be opened (not plugged in, or no permission: install "
                                       "config/udev/99-lapnav-controls.rules)");
    }
    t->foot_map_ = std::make_unique<core::ControlMapper>(f.pedals, c.debounce_ns);
  }
  if (c.gpio) {
    const GpioConfig& g = *c.gpio;
    if (g.device == "sim") {
      t->gpio_ = std::make_unique<sim::SimGpio>(clock, sim::parse_input_script(g.script).value(), t0_ns);
    } else {
      if (const auto e = hal::open_gpio_lines(g.device, g.button_lines, g.led_lines, t->gpio_))
        return core::invalid("controls.gpio", "gpio " + g.device + ": " + gpio_failure(e));
    }
    t->gpio_map_ = std::make_unique<core::ControlMapper>(g.buttons, c.debounce_ns);
    t->leds_ = g.leds;
  }
  t->changes_.reserve(kMaxLightChanges);
  t->thread_ = hal::thread_on_clock(clock, [raw = t.get(), &report] { raw->loop(report); });
  return t;
}

void ControlsThread::loop(hal::RealtimeReport& report) {
  hal::setup_this_thread(kControlsThread, report);
  const hal::Clock& clock = *clock_;
  std::array<std::uint8_t, 64> hid_report{};
  std::uint32_t pedals = 0;
  std::array<core::ControlAction, core::ControlMapper::kMaxBindings> fired{};
  std::optional<std::uint8_t> lit;
  const auto count = [&](std::size_t n) {
    for (std::size_t i = 0; i < n; ++i)
      shared_->fired[static_cast<std::size_t>(fired[i])].fetch_add(1, std::memory_order_release);
  };
  while (!stop_.load(std::memory_order_relaxed)) {
    if (foot_) {
      const int n = foot_->read(hid_report, 10);  // also this loop's period
      if (n > 0) pedals = hid_report[0];
      if (n < 0) {  // unplugged: counted, the pedals read as released, the read retried
        ++losses_;
        pedals = 0;
        clock.sleep_for_ns(100 * hal::kNsPerMs);
      }
      count(foot_map_->update(pedals, clock.now_ns(), fired));
    } else {
      clock.sleep_for_ns(10 * hal::kNsPerMs);
    }
    if (gpio_) {
      std::uint32_t buttons = 0;
      if (gpio_->read_inputs(buttons)) count(gpio_map_->update(buttons, clock.now_ns(), fired));
    }
    const std::uint8_t light = shared_->light.load(std::memory_order_acquire);
    if (light != lit) {
      lit = light;
      if (changes_.size() < changes_.capacity())
        changes_.push_back({clock.now_ns(), static_cast<core::StatusLight>(light)});
      if (gpio_) {
        std::uint32_t bits = 0;
        for (std::size_t k = 0; k < leds_.size(); ++k)
          bits |= (static_cast<std::uint8_t>(leds_[k]) == light ? 1u : 0u) << k;
        gpio_->write_outputs(bits);
      }
    }
  }
}

void ControlsThread::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

ControlsThread::~ControlsThread() { stop(); }

OverlayControls::OverlayControls(bool volume, bool labels, bool tools) {
  const std::uint8_t all = static_cast<std::uint8_t>((volume ? 1 : 0) | (labels ? 2 : 0) | (tools ? 4 : 0));
  states_[0] = all;
  if (std::popcount(all) > 1)
    for (const std::uint8_t one : {std::uint8_t{1}, std::uint8_t{2}, std::uint8_t{4}})
      if (all & one) states_[count_++] = one;
}

void OverlayControls::apply(ControlsShared& shared, std::array<std::uint32_t, core::kControlActions>& applied_total) {
  std::array<std::uint32_t, core::kControlActions> n{};
  for (std::size_t k = 0; k < n.size(); ++k) {
    const std::uint32_t fired = shared.fired[k].load(std::memory_order_acquire);
    n[k] = fired - seen_[k];
    seen_[k] = fired;
    applied_total[k] += n[k];
  }
  if (n[static_cast<std::size_t>(core::ControlAction::toggle_overlay)] % 2) overlay_on_ = !overlay_on_;
  state_ = (state_ + n[static_cast<std::size_t>(core::ControlAction::cycle_layers)]) % count_;
  captures_ += n[static_cast<std::size_t>(core::ControlAction::capture_pose)];
}

}  // namespace lapnav::appliance
