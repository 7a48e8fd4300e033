#pragma once
// Reading YAML config files so that every error names the file, the line and the field, and
// says what was expected (docs/architecture.md "Safety rules"). Shared by every config the app reads.
#include <yaml-cpp/yaml.h>

#include <set>
#include <string>

#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/core/result.hpp"

namespace lapnav::appliance {

core::Error config_error(const std::string& path, const YAML::Mark& mark, const std::string& field,
                         const std::string& what);
// Refuses keys of `node` (a mapping named `name`) that are not in `keys`: a typo must not pass.
core::Status check_keys(const std::string& path, const YAML::Node& node, const std::string& name,
                        const std::set<std::string>& keys);
// Loads `path`; a file that cannot be read or parsed is refused, naming `name` as the field.
core::Result<YAML::Node> load_yaml(const std::string& path, const std::string& name);
// Loads `path` and returns its top-level mapping `name`, checked against `keys`.
core::Result<YAML::Node> section(const std::string& path, const char* name, const std::set<std::string>& keys);

template <class T>
core::Status read(const std::string& path, const YAML::Node& s, const std::string& sec, const char* key, T& out,
                  const char* expected) {
  const YAML::Node n = s[key];
  if (!n) return {};
  try {
    out = n.as<T>();
  } catch (const YAML::Exception&) {
    return config_error(path, n.Mark(), sec + "." + key, std::string("expected ") + expected);
  }
  return {};
}

// A number within [lo, hi]; outside it, or not a number, refused with `expected`.
core::Status read_in_range(const std::string& path, const YAML::Node& s, const std::string& sec, const char* key,
                           double& out, double lo, double hi, const char* expected);

// A pose in the pose form of docs/formats.md {translation_mm: [x, y, z], rotation_wxyz: [w, x, y, z]}; the
// quaternion must be unit within 1e-6 (then renormalised) and every number finite.
core::Status read_pose(const std::string& path, const YAML::Node& s, const std::string& sec, const char* key,
                       core::Pose& out);

core::Status read_ms(const std::string& path, const YAML::Node& s, const char* sec, const char* key, int& out);

#define LAPNAV_TRY(expr) \
  if (auto st_ = (expr); !st_) return st_.error()

}  // namespace lapnav::appliance
