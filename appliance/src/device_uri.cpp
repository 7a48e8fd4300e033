#include "lapnav/appliance/device_uri.hpp"

#include <charconv>

#include "lapnav/hal/serial_port.hpp"

namespace lapnav::appliance {
namespace {

core::Error bad(std::string_view uri, const std::string& why) {
  return core::invalid("--port '" + std::string(uri) + "': " + why);
}

template <class T>
bool to_number(std::string_view s, T& out) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc{} && r.ptr == s.data() + s.size();
}

}  // namespace

core::Result<DeviceUri> parse_device_uri(std::string_view text) {
  DeviceUri d;
  if (text.empty()) return bad(text, "empty");
  if (text == "auto") {
    d.kind = DeviceUri::Kind::automatic;
    return d;
  }
  const std::size_t colon = text.find(':');
  if (text[0] == '/' || text[0] == '.' || colon == std::string_view::npos) {
    d.path = text;
    return d;
  }
  const std::string_view scheme = text.substr(0, colon);
  std::string_view rest = text.substr(colon + 1), query;
  if (const std::size_t q = rest.find('?'); q != std::string_view::npos) {
    query = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  if (scheme == "serial" || scheme == "pty") {
    if (rest.empty()) return bad(text, "no device path after '" + std::string(scheme) + ":'");
    d.path = rest;
  } else if (scheme == "sim") {
    if (rest != "aurora" && rest != "minibird") return bad(text, "sim: takes aurora or minibird");
    d.kind = DeviceUri::Kind::simulated;
    d.sim_protocol = rest;
  } else {
    return bad(text, "unknown scheme '" + std::string(scheme) + "' (serial:, pty:, sim:, auto, or a path)");
  }
  while (!query.empty()) {
    const std::size_t amp = query.find('&');
    const std::string_view item = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
    const std::size_t eq = item.find('=');
    if (eq == std::string_view::npos) return bad(text, "parameter '" + std::string(item) + "' needs a value");
    const std::string_view key = item.substr(0, eq), value = item.substr(eq + 1);
    const bool sim = d.kind == DeviceUri::Kind::simulated;
    if (key == "baud" && scheme != "pty") {
      int b = 0;
      if (!to_number(value, b) || !hal::is_supported_baud(b))
        return bad(text, "baud=" + std::string(value) + " is not a tracker rate");
      d.baud = b;
    } else if (key == "tools" && sim) {
      if (!to_number(value, d.tools) || d.tools < 1 || d.tools > 14) return bad(text, "tools takes 1 to 14");
    } else if (key == "seed" && sim) {
      if (!to_number(value, d.seed)) return bad(text, "seed takes a whole number");
    } else if (key == "faults" && sim) {
      d.faults = value;
    } else {
      return bad(text, "unknown parameter '" + std::string(key) + "' for " + std::string(scheme) + ":");
    }
  }
  return d;
}

}  // namespace lapnav::appliance
