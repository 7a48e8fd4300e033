#pragma once
// What a scene's overlay is drawn from, built once before the loop starts: the patient's CT and
// label meshes (from files, or the simulated phantom), the calibrations the unit uses (from
// files, or the world's truth with the scene's calibration_error), the plan's targets, and, for
// the simulator, the world itself. Only what the scene's layers need is built.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "lapnav/appliance/scene_config.hpp"
#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/core/volume/labels.hpp"
#include "lapnav/render/label_layer.hpp"
#include "lapnav/sim/liver_phantom.hpp"
#include "lapnav/sim/world.hpp"

namespace lapnav::appliance {

struct NamedMesh {
  std::string name;
  render::LabelMesh mesh;
};

struct SceneAssets {
  std::unique_ptr<sim::LiverPhantom> phantom;  // a simulated patient
  std::unique_ptr<sim::World> world;           // the simulator's truth
  std::optional<core::Volume> ct;              // for the volume layer
  std::string ct_description;                  // DICOM: modality, series description and UID; else empty
  std::optional<core::IndexBox> volume_crop;   // the CT's voxels it casts through; none: all
  std::vector<NamedMesh> meshes;               // the shown labels, for the label layer and tool distances
  // The calibrations the unit uses.
  core::CameraModel lens;
  core::Pose T_sensor_camera, T_field_ct;
  std::vector<sim::WorldTarget> targets;  // the plan's points whose overlay error a simulated run reports
};

// t0_ns: the world's start on the host clock (run_scene begins its path again as its loop starts).
core::Result<SceneAssets> build_scene_assets(const SceneConfig& scene, std::int64_t t0_ns);

}  // namespace lapnav::appliance
