#include "yaml_fields.hpp"

namespace lapnav::app {

core::Error config_error(const std::string& path, const YAML::Mark& mark, const std::string& field,
                         const std::string& what) {
  return core::Error{core::ErrorKind::invalid_argument,
                     path + ":" + std::to_string(mark.line + 1) + ": field '" + field + "': " + what};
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
    return core::Error{core::ErrorKind::invalid_argument, path + ": cannot read the file"};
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

core::Status read_ms(const std::string& path, const YAML::Node& s, const char* sec, const char* key, int& out) {
  if (auto st = read(path, s, sec, key, out, "a whole number of milliseconds"); !st) return st;
  if (out < 1 || out > 60000)
    return config_error(path, s[key].Mark(), std::string(sec) + "." + key, "expected 1 to 60000 ms");
  return {};
}

}  // namespace lapnav::app
