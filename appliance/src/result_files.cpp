#include "lapnav/appliance/result_files.hpp"

#include <unistd.h>

#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>

#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::appliance {

namespace fs = std::filesystem;

std::optional<std::string> unwritable(const std::string& out) {
  const fs::path dir = fs::path(out).has_parent_path() ? fs::path(out).parent_path() : fs::path(".");
  if (!fs::is_directory(dir)) return "cannot write " + out + ": " + dir.string() + " is not a directory";
  if (::access(dir.c_str(), W_OK) != 0) return "cannot write " + out + ": " + dir.string() + " is not writable";
  return std::nullopt;
}

std::optional<std::string> write_result(const std::string& path, const YAML::Emitter& y) {
  std::ofstream out(path);
  out << y.c_str() << "\n";
  if (!out) return "cannot write " + path;
  std::printf("wrote %s\n", path.c_str());
  return std::nullopt;
}

void emit_vector(YAML::Emitter& y, const char* name, const Eigen::Vector3d& v) {
  y << YAML::Key << name << YAML::Value << YAML::Flow << YAML::BeginSeq << v.x() << v.y() << v.z() << YAML::EndSeq;
}

void emit_pose(YAML::Emitter& y, const char* name, const core::Pose& p) {
  const Eigen::Quaterniond q = core::canonical(p.rotation);
  y << YAML::Key << name << YAML::Value << YAML::Flow << YAML::BeginMap;
  emit_vector(y, "translation_mm", p.translation_mm);
  y << YAML::Key << "rotation_wxyz" << YAML::Value << YAML::BeginSeq << q.w() << q.x() << q.y() << q.z()
    << YAML::EndSeq;
  y << YAML::EndMap;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  char s[32];
  std::strftime(s, sizeof s, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return s;
}

}  // namespace lapnav::appliance
