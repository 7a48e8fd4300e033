#pragma once
// A scene file (docs/architecture.md "Scenes"; config/scenes/): the
// devices, the camera's sensor and the instrument, the calibrations, the patient's volumes and
// labels, the layers to draw, the safety limits, the real-time settings, and, for simulated
// devices, the world the simulator builds (sim/world.hpp). config/scenes/sim-liver.yaml lists
// every field with its meaning. Paths are relative to the scene file's folder. Every error names
// the file, the line, the field and what was expected.
#include <optional>
#include <string>
#include <vector>

#include "lapnav/core/pipeline/controls.hpp"
#include "lapnav/core/pipeline/overlay_gate.hpp"
#include "lapnav/igtl/server.hpp"
#include "lapnav/sim/sim_capture_card.hpp"
#include "lapnav/sim/trajectory.hpp"
#include "lapnav/sim/world.hpp"

namespace lapnav::appliance {

// The simulator's view of the calibrations: the truth, moved by these seeded errors.
struct CalibrationError {
  std::uint64_t seed = 1;
  double hand_eye_mm = 0, hand_eye_deg = 0;
  double registration_mm = 0, registration_deg = 0;
  double focal_percent = 0;
};

struct SceneWorld {
  sim::WorldConfig world;
  bool coarse_phantom = true;  // the 2 mm grid (quick to build); false: the thesis' 512 x 512 x 90
  sim::JitterModel tracker_noise;
  sim::SimCaptureConfig video;  // timestamp jitter, drops, late frames, unplug
  CalibrationError calibration_error;
};

// The operating room's controls: a foot switch's pedals and GPIO buttons mapped to actions, and
// the status LEDs. A device is "sim" (scripted: sim/sim_controls.hpp) or real: "hid:VVVV:PPPP"
// (hex vendor and product id) for the foot switch, a GPIO chip's name ("gpiochip0") for GPIO.
struct FootSwitchConfig {
  std::string device;
  std::string script;                        // sim only
  std::vector<core::ControlBinding> pedals;  // the report's first byte's bits
};
struct GpioConfig {
  std::string device;
  std::string script;  // sim only; bit k is buttons[k]'s line
  std::vector<unsigned> button_lines;
  std::vector<core::ControlBinding> buttons;  // bit k: button_lines[k]
  std::vector<unsigned> led_lines;            // in the order ok, warning, fault (absent: none)
  std::vector<core::StatusLight> leds;
};
struct ControlsConfig {
  std::int64_t debounce_ns = 20'000'000;
  std::optional<FootSwitchConfig> foot_switch;
  std::optional<GpioConfig> gpio;
};

// The unit's OpenIGTLink server (run_igtl.hpp), and where its IMAGE puts the video's plane.
struct IgtlSettings {
  igtl::ServerConfig server;
  double image_depth_mm = 100;
  bool image_undistorted = true;  // with the scene's lens; false: as captured
};

struct SceneConfig {
  std::string path;
  std::string name;
  // tracker
  std::string tracker_device;
  std::string tracker_config;  // a device file, or empty
  std::string camera_sensor = "0A";
  std::string instrument;           // empty: none
  std::string filter_config;        // empty: the filter's defaults
  std::int64_t time_offset_ns = 0;  // temporal calibration: the pose is taken at capture time + this
  // video
  std::string video_device;
  std::string video_format = "YUYV";
  std::uint32_t width = 768, height = 576;
  double fps = 25;
  // calibrations: files, or "world" (the simulated world's, with its calibration_error)
  std::string camera_calibration, hand_eye, registration;
  // patient: "phantom" (the simulated one) or files
  std::string ct, labels, label_table;
  std::vector<std::string> shown_labels;  // names from the label table; empty: all
  // The volume layer casts only through the box of these labels' voxels (names from the label
  // table); empty: through the whole CT.
  std::vector<std::string> volume_crop_labels;
  std::size_t triangle_budget = 20000;
  int volume_ray_spacing_px = 1;  // the volume layer's rays: every pixel, or every 2nd .. 8th (volume_image.hpp)
  // layers
  bool video_layer = false, volume_layer = false, label_layer = false, tools_layer = false, hud_layer = false;
  // safety
  core::OverlayGateConfig gate;
  std::int64_t video_timeout_ns = 200'000'000;
  // real time
  bool fifo = false, lock_memory = true, cpu_dma_latency = true;
  ControlsConfig controls;
  std::optional<SceneWorld> world;  // present when the scene has a world: section
  // Each run records into a new folder in this one, named by its start (UTC); empty: no recording
  // unless `lapnav run --record` asks.
  std::string record_folder;
  std::optional<IgtlSettings> openigtlink;  // present when the scene serves OpenIGTLink
};

core::Result<SceneConfig> load_scene(const std::string& path);

}  // namespace lapnav::appliance
