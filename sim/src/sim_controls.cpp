#include "lapnav/sim/sim_controls.hpp"

#include <algorithm>
#include <cstdlib>
#include <string>

namespace lapnav::sim {
namespace {

core::Error refuse(std::string_view item, const char* why) {
  return core::invalid("input script item '" + std::string(item) + "': " + why);
}

// The inputs in force at t: the last step at or before it.
std::uint32_t inputs_at(const std::vector<InputStep>& script, double t_s) {
  std::uint32_t bits = 0;
  for (const auto& s : script) {
    if (s.at_s > t_s) break;
    bits = s.inputs;
  }
  return bits;
}

}  // namespace

core::Result<std::vector<InputStep>> parse_input_script(std::string_view script) {
  std::vector<InputStep> steps;
  std::size_t at = 0;
  while (at < script.size()) {
    const std::size_t comma = std::min(script.find(',', at), script.size());
    const std::string item(script.substr(at, comma - at));
    at = comma + 1;
    const std::size_t colon = item.find(':');
    if (colon == std::string::npos) return refuse(item, "expected SECONDS:HEXMASK");
    char* end = nullptr;
    const double t = std::strtod(item.c_str(), &end);
    if (end != item.c_str() + colon || !(t >= 0) || t > 1e6) return refuse(item, "the time is not a number of seconds");
    const std::string mask = item.substr(colon + 1);
    const unsigned long bits = std::strtoul(mask.c_str(), &end, 16);
    if (mask.empty() || *end != '\0' || bits > 0xFFFFFFFFul)
      return refuse(item, "the inputs are not a hex mask of up to 32 bits");
    if (!steps.empty() && t < steps.back().at_s) return refuse(item, "the times go back");
    steps.push_back({t, static_cast<std::uint32_t>(bits)});
  }
  return steps;
}

SimFootSwitch::SimFootSwitch(const hal::Clock& clock, std::vector<InputStep> script, std::int64_t t0_ns)
    : clock_(clock), script_(std::move(script)), t0_ns_(t0_ns) {}

int SimFootSwitch::read(std::span<std::uint8_t> report, int timeout_ms) {
  const std::int64_t deadline = clock_.now_ns() + std::int64_t{timeout_ms} * hal::kNsPerMs;
  if (next_ < script_.size()) {
    const std::int64_t due = t0_ns_ + static_cast<std::int64_t>(script_[next_].at_s * 1e9);
    if (due <= deadline) {
      clock_.sleep_until_ns(due);
      std::fill(report.begin(), report.end(), std::uint8_t{0});
      if (!report.empty()) report[0] = static_cast<std::uint8_t>(script_[next_++].inputs);
      return static_cast<int>(std::min<std::size_t>(report.size(), 8));
    }
  }
  clock_.sleep_until_ns(deadline);
  return 0;
}

SimGpio::SimGpio(const hal::Clock& clock, std::vector<InputStep> script, std::int64_t t0_ns)
    : clock_(clock), script_(std::move(script)), t0_ns_(t0_ns) {}

bool SimGpio::read_inputs(std::uint32_t& bits) {
  bits = inputs_at(script_, static_cast<double>(clock_.now_ns() - t0_ns_) * 1e-9);
  return true;
}

bool SimGpio::write_outputs(std::uint32_t bits) {
  std::lock_guard lock(mutex_);
  outputs_.push_back({clock_.now_ns(), bits});
  return true;
}

std::vector<SimGpio::Output> SimGpio::outputs() const {
  std::lock_guard lock(mutex_);
  return outputs_;
}

}  // namespace lapnav::sim
