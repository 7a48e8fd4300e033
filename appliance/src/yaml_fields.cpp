#include "lapnav/appliance/yaml_fields.hpp"

#include <cmath>

namespace lapnav::appliance {

core::Error config_error(const std::string& path, const YAML::Mark& mark, const std::string& field,
                         const std::string& what) {
  return core::invalid(path + ":" + std::to_string(mark.line + 1) + ": field '" + field + "': " + what);
}

core::Status check_keys(const std::string& path, const YAML::Node& node, const std::string& name,
                        const std::set<std::string>& keys) {
  for (const auto& kv : node) {
    const auto key = kv.first.as<std::string>();
    if (!keys.count(key)) {
      std::string known;
      for (const auto& k : keys) known += (known.empty() ? "" : ", ") + k;
      return config_error(path, kv.first.Mark(), name + "." + key, "unknown field (known: " + known + ")");
    }
  }
  return {};
}

core::Result<YAML::Node> load_yaml(const std::string& path, const std::string& name) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    return core::invalid(path + ": cannot read the file");
  } catch (const YAML::ParserException& e) {
    return config_error(path, e.mark, name, "not valid YAML: " + e.msg);
  }
}

core::Result<YAML::Node> section(const std::string& path, const char* name, const std::set<std::string>& keys) {
  auto loaded = load_yaml(path, name);
  if (!loaded) return loaded.error();
  const YAML::Node root = loaded.value();
  const YAML::Node s = root[name];
  if (!s || !s.IsMap()) return config_error(path, root.Mark(), name, std::string("expected a '") + name + ":' mapping");
  if (auto st = check_keys(path, s, name, keys); !st) return st.error();
  return s;
}

core::Status read_in_range(const std::string& path, const YAML::Node& s, const std::string& sec, const char* key,
                           double& out, double lo, double hi, const char* expected) {
  LAPNAV_TRY(read(path, s, sec, key, out, expected));
  if (s[key] && !(out >= lo && out <= hi))
    return config_error(path, s[key].Mark(), sec + "." + key, std::string("expected ") + expected);
  return {};
}

core::Status read_pose(const std::string& path, const YAML::Node& s, const std::string& sec, const char* key,
                       core::Pose& out) {
  const YAML::Node n = s[key];
  if (!n) return {};
  const std::string field = sec.empty() ? std::string(key) : sec + "." + key;
  const auto numbers = [&](const char* sub, std::size_t count, double* into) -> core::Status {
    const YAML::Node v = n[sub];
    bool ok = v && v.IsSequence() && v.size() == count;
    for (std::size_t i = 0; ok && i < count; ++i) {
      try {
        into[i] = v[i].as<double>();
        ok = std::isfinite(into[i]);
      } catch (const YAML::Exception&) {
        ok = false;
      }
    }
    if (!ok)
      return config_error(path, v ? v.Mark() : n.Mark(), field + "." + sub,
                          "expected " + std::to_string(count) + " finite numbers");
    return {};
  };
  if (!n.IsMap())
    return config_error(path, n.Mark(), field, "expected {translation_mm: [x, y, z], rotation_wxyz: [w, x, y, z]}");
  LAPNAV_TRY(check_keys(path, n, field, {"translation_mm", "rotation_wxyz", "matrix"}));
  double t[3], q[4];
  LAPNAV_TRY(numbers("translation_mm", 3, t));
  LAPNAV_TRY(numbers("rotation_wxyz", 4, q));
  const Eigen::Quaterniond rotation(q[0], q[1], q[2], q[3]);
  if (std::abs(rotation.norm() - 1) > 1e-6)
    return config_error(path, n["rotation_wxyz"].Mark(), field + ".rotation_wxyz",
                        "expected a unit quaternion (its norm is " + std::to_string(rotation.norm()) + ")");
  out = {rotation.normalized(), {t[0], t[1], t[2]}};
  return {};
}

core::Status read_ms(const std::string& path, const YAML::Node& s, const char* sec, const char* key, int& out) {
  if (auto st = read(path, s, sec, key, out, "a whole number of milliseconds"); !st) return st;
  if (out < 1 || out > 60000)
    return config_error(path, s[key].Mark(), std::string(sec) + "." + key, "expected 1 to 60000 ms");
  return {};
}

}  // namespace lapnav::appliance
