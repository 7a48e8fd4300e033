#pragma once
// The simulated laparoscope's picture (the simulated world): the phantom's liver as the
// true camera sees it, through the true lens, with sensor noise. Drawn with the render layer in
// the GL context current on the calling thread:
//   1. the liver's surface mesh (label_surface.hpp), opaque and depth-tested, in a pinhole image
//      as wide and as high as the whole lens' field, in 8 bits (the picture ends in 8 bits, and
//      llvmpipe fills and filters 8 bits faster than floats); tissue-coloured with a faint
//      pattern (so that image features exist), lit by the scope's own light: Phong's headlight
//      with the light falling off as 1/d^2 beyond 150 mm; the abdominal wall behind it a dark
//      uniform red;
//   2. distorted into the lens' image: each lens pixel samples the pinhole image where its ray
//      goes, the exact inverse of the model (CameraModel::undistort), bilinearly;
//   3. Gaussian noise per channel, seeded (read from a table of 2^20 deviates at a random start
//      each frame), and rounded to 8-bit RGB.
// render_surface_points() gives, per lens pixel, the liver point it shows (drawn as floats, in
// an image of its own): the truth a test projects back through the lens model.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/render/gl_objects.hpp"
#include "lapnav/render/mesh_buffers.hpp"
#include "lapnav/render/render_target.hpp"
#include "lapnav/sim/liver_phantom.hpp"
#include "lapnav/sim/sim_capture_card.hpp"

namespace lapnav::sim {

struct SceneCameraOptions {
  double noise_sd = 2;  // 8-bit levels
  unsigned seed = 1;
  std::size_t triangle_budget = 60000;
};

class SceneCamera {
 public:
  static core::Result<SceneCamera> create(const LiverPhantom& phantom, const core::CameraModel& lens,
                                          const SceneCameraOptions& options = {});

  // The lens image (RGB24, top row first) for the camera at T_camera_ct: the camera's own
  // buffer, valid until its next picture. A picture allocates nothing once the first is drawn
  // (the simulated card paints one a frame on its capture thread, beside the unit's threads).
  const std::vector<std::uint8_t>& render_rgb(const core::Pose& T_camera_ct);
  // Per lens pixel: the CT point (mm) it shows and 1, or 0 where it shows no liver or mixes
  // liver and wall (the bilinear sample straddles the outline). x, y, z, flag; top row first.
  core::Result<std::vector<float>> render_surface_points(const core::Pose& T_camera_ct);

 private:
  SceneCamera() = default;
  const std::vector<float>& draw(const core::Pose& T_camera_ct, bool positions);  // into rgba_
  core::CameraModel lens_, pinhole_;
  std::optional<render::RenderTarget> wide_, wide_points_, image_;  // the pinhole picture and CT points; the lens image
  render::MeshBuffers mesh_;
  render::GlObject map_, surface_program_, distort_program_;
  std::vector<float> noise_;       // empty: no noise
  std::vector<float> rgba_;        // the last picture, as drawn
  std::vector<std::uint8_t> rgb_;  // and as 8-bit RGB with its noise
  std::mt19937 rng_;
};

// The scene camera as the simulated capture card's picture (sim_capture_card.hpp): each frame
// drawn at the pose of its capture time, T_camera_ct_at(t_ns), and encoded in the card's format
// (encode_rgb). The painter has a headless GL context of its own, made on the first paint and
// made current for each frame; the calling thread's own current context is restored after each
// paint (the card paints when the driver allocates buffers, polls or stops, on whichever thread
// calls it). The phantom must outlive it. What went wrong (no GL context, a frame of another
// size than the lens') leaves the frame black and is said in `error`, to be read once the
// capture has stopped. When the painter goes, its context goes with it.
struct SceneCameraFeed {
  FramePainter painter;
  std::shared_ptr<std::string> error;
};
SceneCameraFeed scene_camera_feed(const LiverPhantom& phantom, const core::CameraModel& lens,
                                  std::function<core::Pose(std::int64_t t_ns)> T_camera_ct_at,
                                  const SceneCameraOptions& options = {});

}  // namespace lapnav::sim
