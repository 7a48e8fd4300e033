#pragma once
// The unit's real-time loop (docs/architecture.md "The real-time loop"), built from a scene:
//   tracker thread  LinkSupervisor::poll -> PoseFilter::update -> the sensor's PoseHistory,
//                   shared with the render thread under a mutex held only for a push or a query
//                   (never across I/O);
//   camera thread   CaptureSupervisor::next -> a copy into the latest-frame slot (a triple
//                   buffer: a frame the renderer had no time for is a counted drop), the
//                   driver's buffer handed straight back;
//   render thread   (the caller's, with the GL context current) waits for the next frame, takes
//                   the pose at the frame's capture time (plus the temporal calibration; smoothed
//                   with the samples that arrived after it, pose_history.hpp), asks the
//                   overlay gate, composes the layers into an offscreen target, and shows it (a
//                   window) or not (headless); every N-th frame is written as a PNG.
//   controls thread (run_controls.hpp) the foot switch and GPIO buttons, counted for the render
//                   thread; the status LEDs it asks for.
// Each screen's record goes to the frame log as it is shown (frame_log.hpp); the run's summaries
// are kept in fixed memory. No video within the scene's timeout draws the "no video" screen; no
// fault stops the loop.
// Threads and priorities are the table in run_devices.hpp. Once running, a frame allocates
// nothing on the tracker, camera, controls and render threads (the render layer's buffers are
// kept, tested in test_scene by counting operator new).
#include <memory>

#include "lapnav/appliance/run_result.hpp"
#include "lapnav/appliance/scene_assets.hpp"
#include "lapnav/appliance/scene_config.hpp"
#include "lapnav/render/egl_context.hpp"

namespace lapnav::appliance {

// The loop in three parts. start() opens the devices, builds the overlay and starts the tracker,
// camera and controls threads; the render thread is the caller's, with `context` current, and
// it calls all three (it takes the render thread's part in a stepped clock, RunOptions::clock).
// step() shows one screen. finish() stops the threads and gathers the run's result; a loop
// destroyed without it stops its threads all the same.
class RunLoop {
 public:
  static core::Result<std::unique_ptr<RunLoop>> start(const SceneConfig& scene, SceneAssets& assets,
                                                      render::EglContext& context, const RunOptions& options);
  ~RunLoop();
  RunLoop(const RunLoop&) = delete;
  RunLoop& operator=(const RunLoop&) = delete;

  // Shows the next screen: false, and nothing shown, once the run is over (a stop request, its
  // duration or its number of frames).
  bool step();
  core::Result<RunResult> finish();

 private:
  struct State;
  explicit RunLoop(std::unique_ptr<State> state);
  std::unique_ptr<State> s_;
};

// Whether the scene can run on a lockstep clock (RunOptions::clock): only when every device it
// names is simulated, since a real one keeps its own time; a replay's are the recording's.
core::Status check_lockstep(const SceneConfig& scene, bool replay);

// start(), step() until it says the run is over, finish().
core::Result<RunResult> run_scene(const SceneConfig& scene, SceneAssets& assets, render::EglContext& context,
                                  const RunOptions& options);

}  // namespace lapnav::appliance
