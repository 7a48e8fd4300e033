#include "lapnav/sim/faults.hpp"

#include <cmath>
#include <cstdlib>
#include <string>

namespace lapnav::sim {

bool Periodic::active(double t) const {
  if (period_s <= 0 || t < 0) return false;
  return std::fmod(t, period_s) >= period_s - duration_s;
}

bool FaultSpec::any() const {
  return crc > 0 || garbage > 0 || drop > 0 || late > 0 || error > 0 || jump > 0 || missing || out_of_volume ||
         partial || unplug || no_srom_handle || no_tool_handle;
}

namespace {
bool to_double(std::string_view s, double& v) {
  const std::string str(s);
  char* end = nullptr;
  v = std::strtod(str.c_str(), &end);
  return !str.empty() && end == str.c_str() + str.size() && std::isfinite(v);
}
}  // namespace

core::Result<FaultSpec> parse_fault_spec(std::string_view spec) {
  FaultSpec f;
  auto bad = [&](std::string_view item, const std::string& why) {
    return core::invalid("--faults: '" + std::string(item) + "': " + why);
  };
  while (!spec.empty()) {
    const std::size_t comma = spec.find(',');
    const std::string_view item = spec.substr(0, comma);
    spec = comma == std::string_view::npos ? std::string_view{} : spec.substr(comma + 1);
    const std::size_t eq = item.find('=');
    if (eq == std::string_view::npos) return bad(item, "expected NAME=VALUE");
    const std::string_view name = item.substr(0, eq), value = item.substr(eq + 1);
    double* rate = name == "crc"       ? &f.crc
                   : name == "garbage" ? &f.garbage
                   : name == "drop"    ? &f.drop
                   : name == "late"    ? &f.late
                   : name == "error"   ? &f.error
                   : name == "jump"    ? &f.jump
                                       : nullptr;
    if (rate) {
      if (!to_double(value, *rate) || *rate < 0 || *rate > 1) return bad(item, "a rate must be a number in 0..1");
      continue;
    }
    std::optional<Periodic>* periodic = name == "missing"   ? &f.missing
                                        : name == "oov"     ? &f.out_of_volume
                                        : name == "partial" ? &f.partial
                                        : name == "unplug"  ? &f.unplug
                                                            : nullptr;
    if (periodic) {
      const std::size_t colon = value.find(':');
      Periodic p;
      if (colon == std::string_view::npos || !to_double(value.substr(0, colon), p.period_s) ||
          !to_double(value.substr(colon + 1), p.duration_s) || p.period_s <= 0 || p.duration_s <= 0 ||
          (name != "unplug" && p.duration_s >= p.period_s))
        return bad(item, "expected SECONDS:SECONDS, both positive (a period longer than its duration)");
      *periodic = p;
      continue;
    }
    if (name == "nosrom" || name == "notool") {
      const std::string v(value);
      char* end = nullptr;
      const unsigned long h = std::strtoul(v.c_str(), &end, 16);
      if (v.size() != 2 || end != v.c_str() + 2) return bad(item, "expected a 2-digit hex port handle");
      (name == "nosrom" ? f.no_srom_handle : f.no_tool_handle) = static_cast<unsigned>(h);
      continue;
    }
    return bad(item,
               "unknown fault (crc, garbage, drop, late, error, jump, missing, oov, partial, unplug, nosrom, notool)");
  }
  return f;
}

core::Status check_bird_faults(const FaultSpec& f) {
  std::string unsupported;
  auto note = [&](bool present, const char* name) {
    if (present) unsupported += (unsupported.empty() ? "" : ", ") + std::string(name);
  };
  note(f.crc > 0, "crc");
  note(f.late > 0, "late");
  note(f.error > 0, "error");
  note(f.jump > 0, "jump");
  note(f.missing.has_value(), "missing");
  note(f.out_of_volume.has_value(), "oov");
  note(f.partial.has_value(), "partial");
  note(f.no_srom_handle.has_value(), "nosrom");
  note(f.no_tool_handle.has_value(), "notool");
  if (unsupported.empty()) return {};
  return core::invalid("--faults: the minibird emulator models garbage, drop and unplug only, not " + unsupported);
}

}  // namespace lapnav::sim
