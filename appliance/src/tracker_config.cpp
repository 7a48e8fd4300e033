#include "lapnav/appliance/tracker_config.hpp"

#include "lapnav/appliance/yaml_fields.hpp"

namespace lapnav::appliance {

core::Status load_aurora_config(const std::string& path, emtracker::AuroraConfig& cfg) {
  auto s = section(path, "aurora",
                   {"baud", "hardware_flow_control", "reply", "probe_timeout_ms", "reset_timeout_ms", "init_timeout_ms",
                    "tracking_timeout_ms"});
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
  if (cfg.birds < 1 || cfg.birds > 14)
    return config_error(path, n["birds"].Mark(), "minibird.birds", "expected 1 to 14");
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

}  // namespace lapnav::appliance
