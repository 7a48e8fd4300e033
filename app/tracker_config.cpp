#include "tracker_config.hpp"

#include <yaml-cpp/yaml.h>

#include <set>

namespace lapnav::app {
namespace {

core::Error config_error(const std::string& path, const YAML::Mark& mark, const std::string& field,
                         const std::string& what) {
  return core::Error{core::ErrorKind::invalid_argument,
                     path + ":" + std::to_string(mark.line + 1) + ": field '" + field + "': " + what};
}

// Reads the top-level section and refuses unknown keys (a typo must not pass silently).
core::Result<YAML::Node> section(const std::string& path, const char* name, const std::set<std::string>& keys) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    return core::Error{core::ErrorKind::invalid_argument, path + ": cannot read the file"};
  } catch (const YAML::ParserException& e) {
    return config_error(path, e.mark, name, "not valid YAML: " + e.msg);
  }
  const YAML::Node s = root[name];
  if (!s || !s.IsMap()) return config_error(path, root.Mark(), name, std::string("expected a '") + name + ":' mapping");
  for (const auto& kv : s) {
    const auto key = kv.first.as<std::string>();
    if (!keys.count(key)) {
      std::string known;
      for (const auto& k : keys) known += (known.empty() ? "" : ", ") + k;
      return config_error(path, kv.first.Mark(), std::string(name) + "." + key, "unknown field (known: " + known + ")");
    }
  }
  return s;
}

template <class T>
core::Status read(const std::string& path, const YAML::Node& s, const char* sec, const char* key, T& out,
                  const char* expected) {
  const YAML::Node n = s[key];
  if (!n) return {};
  try {
    out = n.as<T>();
  } catch (const YAML::Exception&) {
    return config_error(path, n.Mark(), std::string(sec) + "." + key, std::string("expected ") + expected);
  }
  return {};
}

core::Status read_ms(const std::string& path, const YAML::Node& s, const char* sec, const char* key, int& out) {
  if (auto st = read(path, s, sec, key, out, "a whole number of milliseconds"); !st) return st;
  if (out < 1 || out > 60000)
    return config_error(path, s[key].Mark(), std::string(sec) + "." + key, "expected 1 to 60000 ms");
  return {};
}

#define LAPNAV_TRY(expr) \
  if (auto st_ = (expr); !st_) return st_

}  // namespace

core::Status load_aurora_config(const std::string& path, emtracker::AuroraConfig& cfg) {
  auto s = section(path, "aurora",
                   {"baud", "hardware_flow_control", "reply", "probe_timeout_ms", "reset_timeout_ms",
                    "init_timeout_ms", "tracking_timeout_ms"});
  if (!s) return s.error();
  const YAML::Node& n = s.value();
  LAPNAV_TRY(read(path, n, "aurora", "baud", cfg.baud, "a baud rate"));
  if (emtracker::ndi_baud_code(cfg.baud) < 0)
    return config_error(path, n["baud"].Mark(), "aurora.baud",
                        "expected one of 9600, 14400, 19200, 38400, 57600, 115200, 230400, 921600, 1228739");
  LAPNAV_TRY(read(path, n, "aurora", "hardware_flow_control", cfg.hardware_flow_control, "true or false"));
  std::string reply = cfg.use_bx ? "bx" : "tx";
  LAPNAV_TRY(read(path, n, "aurora", "reply", reply, "bx or tx"));
  if (reply != "bx" && reply != "tx") return config_error(path, n["reply"].Mark(), "aurora.reply", "expected bx or tx");
  cfg.use_bx = reply == "bx";
  LAPNAV_TRY(read_ms(path, n, "aurora", "probe_timeout_ms", cfg.probe_timeout_ms));
  LAPNAV_TRY(read_ms(path, n, "aurora", "reset_timeout_ms", cfg.reset_timeout_ms));
  LAPNAV_TRY(read_ms(path, n, "aurora", "init_timeout_ms", cfg.init_timeout_ms));
  LAPNAV_TRY(read_ms(path, n, "aurora", "tracking_timeout_ms", cfg.tracking_timeout_ms));
  return {};
}

core::Status load_bird_config(const std::string& path, emtracker::BirdConfig& cfg) {
  auto s = section(path, "minibird", {"baud", "birds", "format", "stream", "rts_reset_ms", "wake_ms"});
  if (!s) return s.error();
  const YAML::Node& n = s.value();
  LAPNAV_TRY(read(path, n, "minibird", "baud", cfg.baud, "a baud rate"));
  if (!hal::is_supported_baud(cfg.baud) || cfg.baud > 115200)
    return config_error(path, n["baud"].Mark(), "minibird.baud",
                        "expected one of 2400, 4800, 9600, 19200, 38400, 57600, 115200 (the DIP switches)");
  LAPNAV_TRY(read(path, n, "minibird", "birds", cfg.birds, "a number of birds"));
  if (cfg.birds < 1 || cfg.birds > 14) return config_error(path, n["birds"].Mark(), "minibird.birds", "expected 1 to 14");
  std::string format(emtracker::bird::to_string(cfg.format));
  LAPNAV_TRY(read(path, n, "minibird", "format", format, "a record format name"));
  const auto f = emtracker::bird::format_from_name(format);
  if (!f)
    return config_error(path, n["format"].Mark(), "minibird.format",
                        "expected position, angles, matrix, position_angles, position_matrix, quaternion or "
                        "position_quaternion");
  cfg.format = *f;
  LAPNAV_TRY(read(path, n, "minibird", "stream", cfg.stream, "true or false"));
  LAPNAV_TRY(read_ms(path, n, "minibird", "rts_reset_ms", cfg.rts_reset_ms));
  LAPNAV_TRY(read_ms(path, n, "minibird", "wake_ms", cfg.wake_ms));
  return {};
}

}  // namespace lapnav::app
