#include "lapnav/appliance/filter_config.hpp"

#include <cmath>
#include <numbers>

#include "lapnav/appliance/yaml_fields.hpp"

namespace lapnav::appliance {
namespace {

const std::set<std::string> kFields = {"model",
                                       "responsiveness_hz",
                                       "nominal_rate_hz",
                                       "position_process_noise",
                                       "rotation_process_noise",
                                       "position_sigma_mm",
                                       "rotation_sigma_deg",
                                       "quality_reference_mm",
                                       "gate_probability",
                                       "reinit_after_rejections",
                                       "reinit_gap_ms",
                                       "horizon_ms",
                                       "smoothing_steps",
                                       "five_dof",
                                       "learn_noise",
                                       "noise_window_s",
                                       "noise_max_ratio"};

struct Reader {
  const std::string& path;
  const YAML::Node& node;
  std::string name;

  core::Status number(const char* key, double& out, double lo, double hi, const char* expected) const {
    return read_in_range(path, node, name, key, out, lo, hi, expected);
  }
};

core::Status read_filter_fields(const std::string& path, const YAML::Node& n, const std::string& name,
                                core::PoseFilterConfig& c) {
  const Reader r{path, n, name};
  if (n["model"]) {
    std::string model;
    LAPNAV_TRY(read(path, n, name, "model", model, "cv or ca"));
    if (model != "cv" && model != "ca")
      return config_error(path, n["model"].Mark(), name + ".model", "expected cv or ca");
    c.model = model == "cv" ? core::MotionModel::constant_velocity : core::MotionModel::constant_acceleration;
  }
  LAPNAV_TRY(r.number("responsiveness_hz", c.responsiveness_hz, 1e-3, 100, "0.001 to 100 Hz"));
  LAPNAV_TRY(r.number("nominal_rate_hz", c.nominal_rate_hz, 0.1, 10000, "0.1 to 10000 Hz"));
  for (auto [key, slot] : {std::pair{"position_process_noise", &c.position_process_noise},
                           std::pair{"rotation_process_noise", &c.rotation_process_noise}}) {
    if (!n[key]) continue;
    double q = 0;
    LAPNAV_TRY(r.number(key, q, 1e-30, 1e30, "a positive spectral density"));
    *slot = q;
  }
  LAPNAV_TRY(r.number("position_sigma_mm", c.position_sigma_mm, 1e-6, 1e3, "1e-6 to 1000 mm"));
  double rot_deg = c.rotation_sigma_rad * 180 / std::numbers::pi;
  LAPNAV_TRY(r.number("rotation_sigma_deg", rot_deg, 1e-6, 90, "1e-6 to 90 degrees"));
  c.rotation_sigma_rad = rot_deg * std::numbers::pi / 180;
  LAPNAV_TRY(r.number("quality_reference_mm", c.quality_reference_mm, 1e-6, 1e3, "1e-6 to 1000 mm"));
  LAPNAV_TRY(r.number("gate_probability", c.gate_probability, 0.5, 1.0, "a probability from 0.5 to 1 (1: no gate)"));
  LAPNAV_TRY(read(path, n, name, "reinit_after_rejections", c.reinit_after_rejections, "a whole number"));
  if (n["reinit_after_rejections"] && (c.reinit_after_rejections < 1 || c.reinit_after_rejections > 1000))
    return config_error(path, n["reinit_after_rejections"].Mark(), name + ".reinit_after_rejections",
                        "expected 1 to 1000");
  int gap_ms = static_cast<int>(c.reinit_gap_ns / 1'000'000), horizon_ms = static_cast<int>(c.horizon_ns / 1'000'000);
  LAPNAV_TRY(read_ms(path, n, name.c_str(), "reinit_gap_ms", gap_ms));
  LAPNAV_TRY(read_ms(path, n, name.c_str(), "horizon_ms", horizon_ms));
  c.reinit_gap_ns = std::int64_t{gap_ms} * 1'000'000;
  c.horizon_ns = std::int64_t{horizon_ms} * 1'000'000;
  LAPNAV_TRY(read(path, n, name, "smoothing_steps", c.smoothing_steps, "a whole number"));
  if (n["smoothing_steps"] && (c.smoothing_steps < 0 || c.smoothing_steps > 64))
    return config_error(path, n["smoothing_steps"].Mark(), name + ".smoothing_steps", "expected 0 (off) to 64");
  LAPNAV_TRY(read(path, n, name, "five_dof", c.five_dof, "true or false"));
  LAPNAV_TRY(read(path, n, name, "learn_noise", c.learn_noise, "true or false"));
  LAPNAV_TRY(r.number("noise_window_s", c.noise_window_s, 0.5, 600, "0.5 to 600 seconds"));
  LAPNAV_TRY(r.number("noise_max_ratio", c.noise_max_ratio, 1, 1000, "1 (learn nothing above the sigmas) to 1000"));
  return {};
}

}  // namespace

core::Status load_filter_config(const std::string& path, FilterSettings& out) {
  std::set<std::string> keys = kFields;
  keys.insert("tools");
  auto s = section(path, "filter", keys);
  if (!s) return s.error();
  const YAML::Node& n = s.value();
  LAPNAV_TRY(read_filter_fields(path, n, "filter", out.defaults));
  const YAML::Node tools = n["tools"];
  if (!tools) return {};
  if (!tools.IsMap())
    return config_error(path, tools.Mark(), "filter.tools", "expected a mapping of tool name to settings");
  for (const auto& kv : tools) {
    const std::string tool = kv.first.as<std::string>();
    const std::string name = "filter.tools." + tool;
    if (!kv.second.IsMap()) return config_error(path, kv.second.Mark(), name, "expected a mapping of settings");
    LAPNAV_TRY(check_keys(path, kv.second, name, kFields));
    core::PoseFilterConfig c = out.defaults;
    LAPNAV_TRY(read_filter_fields(path, kv.second, name, c));
    out.tools[tool] = c;
  }
  return {};
}

}  // namespace lapnav::appliance
