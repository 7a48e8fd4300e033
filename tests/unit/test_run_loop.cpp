// The unit's loop as a library (appliance/run_loop.hpp): started on the main job's scene, every
// device simulated and every thread on one lockstep clock, stepped one screen at a time and
// finished, its screens scored against the simulator's truth and its timing against the video's;
// a loop dropped unfinished stops its threads. And the scene reader's refusals, naming the file,
// the line and the field.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <string>
#include <tuple>

#include "gl_fixture.hpp"
#include "lapnav/appliance/run_loop.hpp"
#include "lapnav/appliance/scene_assets.hpp"
#include "lapnav/appliance/scene_config.hpp"
#include "lapnav/hal/clock.hpp"
#include "lapnav/sim/lockstep_clock.hpp"

namespace lapnav::appliance {
namespace {

constexpr const char* kScene = LAPNAV_SOURCE_DIR "/config/scenes/sim-liver.yaml";

// This process's threads of that name (hal::setup_this_thread names the loop's).
int threads_named(const std::string& name) {
  int n = 0;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream comm(task.path() / "comm");
    std::string line;
    n += std::getline(comm, line) && line == name;
  }
  return n;
}

class RunLoopTest : public render::GlTest {
 protected:
  void SetUp() override {
    auto scene = load_scene(kScene);
    ASSERT_TRUE(scene) << scene.error().message;
    scene_ = scene.value();
    scene_.lock_memory = scene_.cpu_dma_latency = false;  // a test process keeps its memory as it is
    auto assets = build_scene_assets(scene_, clock_.now_ns());
    ASSERT_TRUE(assets) << assets.error().message;
    assets_ = std::move(assets.value());
  }
  RunOptions lockstep_options() const {
    RunOptions options;
    options.clock = &clock_;
    return options;
  }
  sim::LockstepClock clock_;
  SceneConfig scene_;
  SceneAssets assets_;
};

TEST_F(RunLoopTest, StepsOneScreenAtATimeAndScoresEachAgainstTheTruth) {
  RunOptions options = lockstep_options();
  options.frames = 30;
  auto loop = RunLoop::start(scene_, assets_, *context_, options);
  ASSERT_TRUE(loop) << loop.error().message;
  int steps = 0;
  while (loop.value()->step()) ++steps;
  EXPECT_EQ(steps, 30);
  EXPECT_FALSE(loop.value()->step());  // over: nothing more is shown
  auto result = loop.value()->finish();
  ASSERT_TRUE(result) << result.error().message;
  const RunResult& r = result.value();
  EXPECT_EQ(r.frames, 30u);
  EXPECT_EQ(std::accumulate(r.frames_by_reason.begin(), r.frames_by_reason.end(), std::uint64_t{0}), r.frames);
  EXPECT_EQ(r.gl_errors, 0u);
  EXPECT_EQ(r.link.crc_errors + r.link.link_losses, 0u);
  // Hidden only while the tracker's first samples come in, never for a reason the simulated scene
  // has none of: on the lockstep clock no frame waits, however slow the build.
  for (const auto reason :
       {core::HideReason::no_calibration, core::HideReason::tracker_link_down, core::HideReason::tool_missing,
        core::HideReason::out_of_volume, core::HideReason::gate_rejected, core::HideReason::partially_out,
        core::HideReason::high_rms, core::HideReason::no_video, core::HideReason::switched_off})
    EXPECT_EQ(r.frames_by_reason[static_cast<std::size_t>(reason)], 0u) << core::name(reason);
  EXPECT_GE(r.frames_by_reason[static_cast<std::size_t>(core::HideReason::none)], 25u);
  // The clock stands while the unit draws: each screen is drawn in no time, one a period of the
  // 25 Hz video, none late; only the frames queued while the devices opened come at once.
  EXPECT_EQ(r.video_fps, 25.0);
  EXPECT_EQ(r.stages.render.max(), 0.0);
  EXPECT_NEAR(r.stages.render_period.quantile(0.5), 40.0, 1.0);
  EXPECT_LT(r.stages.render_period.max(), 40.0 + 1.0);
  EXPECT_LE(static_cast<double>(r.ended_ns - r.started_ns) / 1e6, 30 * 40.0);
  // The scene's calibrations are wrong on purpose by about 1 mm and 0.3 degrees: a few pixels,
  // about a millimetre (docs/accuracy.md), never tens.
  ASSERT_GT(r.error_px.count(), 0u);
  EXPECT_GT(r.error_mm.mean(), 0.2);
  EXPECT_LT(r.error_mm.mean(), 4.0);
  EXPECT_LT(r.error_px.quantile(0.95), 25.0);
  EXPECT_LT(r.tracker_px.mean(), 3.0);  // the tracker and filter alone
}

TEST_F(RunLoopTest, ALoopDroppedUnfinishedStopsItsThreads) {
  // Its threads wait on the lockstep clock: stopping them must not wait for the clock to move.
  const RunOptions options = lockstep_options();
  auto loop = RunLoop::start(scene_, assets_, *context_, options);
  ASSERT_TRUE(loop) << loop.error().message;
  // Each thread names itself as it starts (hal::setup_this_thread): start() may return first.
  // Waited for on the wall clock, which the loop's threads need not move.
  const hal::Clock& clock = hal::monotonic_clock();
  int running = 0;
  for (const std::int64_t end = clock.now_ns() + 5 * hal::kNsPerS; running != 2 && clock.now_ns() < end;
       clock.sleep_for_ns(10 * hal::kNsPerMs))
    running = threads_named("lapnav-tracker") + threads_named("lapnav-camera");
  EXPECT_EQ(running, 2);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(loop.value()->step());
  loop.value().reset();
  EXPECT_EQ(threads_named("lapnav-tracker") + threads_named("lapnav-camera"), 0);
}

TEST(SceneFile, ABadFieldIsRefusedNamingTheFileTheLineAndTheField) {
  std::ifstream in(kScene);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string path = ::testing::TempDir() + "bad-scene.yaml";
  const std::string filter = std::string("filter: ") + LAPNAV_SOURCE_DIR "/config/filter.yaml";
  for (const auto& [from, to, sentence] : {
           std::tuple{"size: 768x576", "size: 768by576", "field 'video.size': expected WIDTHxHEIGHT"},
           std::tuple{"max_pose_age_ms: 100", "max_pose_age_ms: 0", "field 'safety.max_pose_age_ms': expected a time"},
           std::tuple{"layers: [video, labels", "layers: [video, sparkles",
                      "field 'layers': 'sparkles' is not a layer"},
       }) {
    std::string edited = text;
    edited.replace(edited.find("filter: ../filter.yaml"), std::string("filter: ../filter.yaml").size(), filter);
    const auto at = edited.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    edited.replace(at, std::string(from).size(), to);
    std::ofstream(path) << edited;
    const long line = std::count(edited.begin(), edited.begin() + static_cast<long>(at), '\n') + 1;
    auto scene = load_scene(path);
    ASSERT_FALSE(scene) << from;
    EXPECT_EQ(scene.error().message.rfind(path + ":" + std::to_string(line) + ": ", 0), 0u) << scene.error().message;
    EXPECT_NE(scene.error().message.find(sentence), std::string::npos) << scene.error().message;
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace lapnav::appliance
