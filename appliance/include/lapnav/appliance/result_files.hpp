#pragma once
// Writing a command's result file (calibrations, registrations): the output's folder is checked
// before the work starts, so nothing is computed only to be lost; poses are written in
// the pose form of docs/formats.md `NAME: {translation_mm: [x, y, z], rotation_wxyz: [w, x, y, z]}`.
#include <yaml-cpp/yaml.h>

#include <optional>
#include <string>

#include "lapnav/core/geometry/pose.hpp"

namespace lapnav::appliance {

// Why `path` cannot be written (its folder is missing or not writable), or nullopt.
std::optional<std::string> unwritable(const std::string& path);

// Writes the document and prints "wrote PATH"; the sentence when it cannot.
std::optional<std::string> write_result(const std::string& path, const YAML::Emitter& y);

void emit_pose(YAML::Emitter& y, const char* name, const core::Pose& p);
void emit_vector(YAML::Emitter& y, const char* name, const Eigen::Vector3d& v);

// Now in ISO 8601, UTC.
std::string utc_now();

}  // namespace lapnav::appliance
