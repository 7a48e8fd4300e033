#include "lapnav/appliance/scene_assets.hpp"

#include <spdlog/spdlog.h>

#include <numbers>

#include "lapnav/appliance/label_table.hpp"
#include "lapnav/appliance/yaml_fields.hpp"
#include "lapnav/core/volume/label_surface.hpp"
#include "lapnav/io/camera_file.hpp"
#include "lapnav/io/volume_file.hpp"
#include "lapnav/sim/trajectory.hpp"

namespace lapnav::appliance {
namespace {

// A seeded rigid error: `deg` about a random axis and `mm` along a random direction.
core::Pose seeded_error(std::uint64_t seed, std::uint64_t which, double mm, double deg) {
  Eigen::Vector3d axis, direction;
  for (int i = 0; i < 3; ++i) {
    axis[i] = sim::gaussian(seed, 8000 + which, 0, static_cast<std::uint64_t>(i));
    direction[i] = sim::gaussian(seed, 8000 + which, 1, static_cast<std::uint64_t>(i));
  }
  return {Eigen::Quaterniond(Eigen::AngleAxisd(deg * std::numbers::pi / 180, axis.normalized())),
          mm * direction.normalized()};
}

core::Result<core::Pose> read_pose_file(const std::string& path, const char* key) {
  auto root = load_yaml(path, key);
  if (!root) return root.error();
  if (!root.value()[key]) return core::invalid(path + ": no " + key + " in the file");
  core::Pose p;
  if (auto s = read_pose(path, root.value(), "", key, p); !s) return s.error();
  return p;
}

// A calibration pose the scene names: "world" (the truth, moved by the scene's error) or a file
// with `key` in the pose form of docs/formats.md.
core::Result<core::Pose> calibration_pose(const std::string& source, const char* key, const core::Pose& truth,
                                          const core::Pose& error) {
  if (source == "world") return truth * error;
  return read_pose_file(source, key);
}

core::Status load_calibrations(const SceneConfig& scene, SceneAssets& a) {
  const SceneWorld* w = scene.world ? &*scene.world : nullptr;
  if (scene.camera_calibration == "world") {
    a.lens = w->world.lens;
    const double f = 1 + w->calibration_error.focal_percent / 100;
    a.lens.fx *= f, a.lens.fy *= f;
  } else if (!scene.camera_calibration.empty()) {
    auto lens = io::read_camera_model(scene.camera_calibration);
    if (!lens) return lens.error();
    a.lens = lens.value();
    if (a.lens.width != scene.width || a.lens.height != scene.height)
      return core::invalid(scene.camera_calibration + ": calibrated for " + std::to_string(a.lens.width) + "x" +
                           std::to_string(a.lens.height) + ", the scene's video is " + std::to_string(scene.width) +
                           "x" + std::to_string(scene.height));
  }
  if (!scene.hand_eye.empty()) {
    const CalibrationError* e = w ? &w->calibration_error : nullptr;
    auto p = calibration_pose(scene.hand_eye, "T_sensor_camera", w ? w->world.T_sensor_camera : core::Pose{},
                              e ? seeded_error(e->seed, 1, e->hand_eye_mm, e->hand_eye_deg) : core::Pose{});
    if (!p) return p.error();
    a.T_sensor_camera = p.value();
  }
  if (!scene.registration.empty()) {
    const CalibrationError* e = w ? &w->calibration_error : nullptr;
    auto p = calibration_pose(scene.registration, "T_field_ct", w ? w->world.T_field_ct : core::Pose{},
                              e ? seeded_error(e->seed, 2, e->registration_mm, e->registration_deg) : core::Pose{});
    if (!p) return p.error();
    a.T_field_ct = p.value();
  }
  return {};
}

bool names(const std::vector<std::string>& list, const std::string& name) {
  return std::find(list.begin(), list.end(), name) != list.end();
}

core::Status check_names(const SceneConfig& scene, const char* field, const std::vector<std::string>& list,
                         const core::LabelTable& table) {
  for (const auto& name : list)
    if (std::none_of(table.labels.begin(), table.labels.end(), [&](const core::Label& l) { return l.name == name; }))
      return core::invalid(scene.path + ": " + field + ": no label named '" + name + "' in the label table");
  return {};
}

core::Status build_meshes(const SceneConfig& scene, const core::Volume& labels, const core::LabelTable& table,
                          SceneAssets& a) {
  for (const core::Label& l : table.labels) {
    if (!scene.shown_labels.empty() && !names(scene.shown_labels, l.name)) continue;
    auto s = core::label_surface(labels, l.value, {.triangle_budget = scene.triangle_budget});
    if (!s) return core::invalid("label '" + l.name + "': " + s.error().message);
    if (s.value().mesh.indices.empty()) {
      spdlog::warn("label '{}' has no voxels: nothing to draw", l.name);
      continue;
    }
    a.meshes.push_back({l.name,
                        {std::move(s.value().mesh), Eigen::Vector3f(l.colour[0], l.colour[1], l.colour[2]) / 255.0f,
                         static_cast<float>(l.opacity)}});
  }
  return {};
}

// The CT's voxels that the volume layer casts through (patient.volume_crop): the box of the
// named labels' voxels, carried into the CT's grid.
core::Result<core::IndexBox> volume_crop(const SceneConfig& scene, const core::Volume& labels,
                                         const core::LabelTable& table, const core::Volume& ct) {
  std::vector<std::uint16_t> values;
  for (const core::Label& l : table.labels)
    if (names(scene.volume_crop_labels, l.name)) values.push_back(l.value);
  const auto box = core::label_bounds(labels, values);
  if (!box)
    return core::invalid(scene.path + ": patient.volume_crop: the labels it names have no voxels in " + scene.labels);
  const auto in_ct = core::box_in(labels.geometry, *box, ct.geometry);
  if (!in_ct)
    return core::invalid(scene.path + ": patient.volume_crop: the labels it names lie outside the CT (" + scene.ct +
                         ")");
  return *in_ct;
}

}  // namespace

core::Result<SceneAssets> build_scene_assets(const SceneConfig& scene, std::int64_t t0_ns) {
  SceneAssets a;
  if (scene.world) {
    a.phantom = std::make_unique<sim::LiverPhantom>(sim::make_liver_phantom(
        scene.world->coarse_phantom ? sim::LiverPhantomOptions::coarse() : sim::LiverPhantomOptions{}));
    a.world = std::make_unique<sim::World>(*a.phantom, scene.world->world, t0_ns);
    a.targets = a.world->targets();
  }
  LAPNAV_TRY(load_calibrations(scene, a));
  if (scene.volume_layer) {
    if (scene.ct == "phantom") {
      a.ct = a.phantom->ct;
    } else {
      auto v = io::read_volume(scene.ct);
      if (!v) return v.error();
      a.ct = std::move(v.value().volume);
      a.ct_description = v.value().description;
    }
  }
  const bool meshes = scene.label_layer || scene.tools_layer,
             crop = scene.volume_layer && !scene.volume_crop_labels.empty();
  if ((meshes || crop) && !scene.labels.empty()) {
    std::optional<core::Volume> file;
    std::optional<core::LabelTable> file_table;
    if (scene.labels != "phantom") {
      auto v = io::read_volume(scene.labels);
      if (!v) return v.error();
      file = std::move(v.value().volume);
      auto t = read_label_table(scene.label_table);
      if (!t) return t.error();
      file_table = std::move(t.value());
    }
    const core::Volume& labels = file ? *file : a.phantom->labels;
    const core::LabelTable& table = file_table ? *file_table : a.phantom->table;
    LAPNAV_TRY(check_names(scene, "patient.show", scene.shown_labels, table));
    LAPNAV_TRY(check_names(scene, "patient.volume_crop", scene.volume_crop_labels, table));
    if (meshes) LAPNAV_TRY(build_meshes(scene, labels, table, a));
    if (crop) {
      auto box = volume_crop(scene, labels, table, *a.ct);
      if (!box) return box.error();
      a.volume_crop = box.value();
    }
  }
  return a;
}

}  // namespace lapnav::appliance
