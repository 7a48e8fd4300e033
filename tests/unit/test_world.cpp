// The simulated world: its poses obey eq. 4.16, the laparoscope's shaft stays in its trocar and
// keeps the liver's targets in view, breathing moves the liver by its amplitude, and the real
// Aurora driver, reading the emulator that the world moves, measures the world's sensor pose at
// each sample's host time.
#include <gtest/gtest.h>

#include <array>

#include "emulator_rig.hpp"
#include "lapnav/emtracker/aurora_tracker.hpp"
#include "lapnav/emtracker/link_supervisor.hpp"
#include "lapnav/hal/posix_serial_port.hpp"
#include "lapnav/sim/aurora_emulator.hpp"
#include "lapnav/sim/overlay_truth.hpp"
#include "lapnav/sim/sim_controls.hpp"
#include "lapnav/sim/world.hpp"

namespace lapnav::sim {
namespace {

constexpr std::int64_t kMs = 1'000'000;

const LiverPhantom& phantom() {
  static const LiverPhantom p = make_liver_phantom(LiverPhantomOptions::coarse());
  return p;
}

WorldConfig config() {
  WorldConfig c;
  c.seed = 5;
  c.T_field_ct = {Eigen::Quaterniond(Eigen::AngleAxisd(2.5, Eigen::Vector3d(0.3, 1, 0.2).normalized())),
                  {-30, 40, -320}};
  c.T_sensor_camera = {Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX())), {4, -3, -25}};
  c.lens.width = 768, c.lens.height = 576, c.lens.fx = c.lens.fy = 520, c.lens.cx = 383.5, c.lens.cy = 287.5;
  c.lens.k1 = -0.3, c.lens.k2 = 0.1;
  return c;
}

TEST(World, PosesComposeByEquation416) {
  const World w(phantom(), config(), 0);
  for (std::int64_t t = 0; t < 60'000 * kMs; t += 777 * kMs) {
    const core::Pose eq416 = w.config().T_sensor_camera.inverse() * w.T_field_sensor(t).inverse() * w.T_field_ct(t);
    EXPECT_LT(core::translation_distance_mm(eq416, w.T_camera_ct(t)), 1e-9);
    EXPECT_LT(core::rotation_distance_rad(eq416, w.T_camera_ct(t)), 1e-12);
  }
}

TEST(World, TheScopePivotsInItsTrocarAndKeepsTheTargetsInView) {
  const World w(phantom(), config(), 0);
  const Eigen::Vector3d trocar_field =
      w.config().T_field_ct.apply(phantom().liver_centre_mm + w.config().scope.trocar_ct_mm);
  ASSERT_GE(w.targets().size(), 4u);  // the tumour and the bifurcations
  EXPECT_EQ(w.targets().front().name, "tumour centre");
  double min_depth = 1e9, max_depth = 0;
  for (std::int64_t t = 0; t < 120'000 * kMs; t += 250 * kMs) {
    const core::Pose T_field_camera = w.T_field_camera(t);
    // The trocar lies on the optical axis, behind the camera.
    const Eigen::Vector3d trocar_camera = T_field_camera.inverse().apply(trocar_field);
    EXPECT_LT(trocar_camera.head<2>().norm(), 1e-9);
    EXPECT_LT(trocar_camera.z(), 0);
    min_depth = std::min(min_depth, -trocar_camera.z());
    max_depth = std::max(max_depth, -trocar_camera.z());
    const auto tumour_px = w.config().lens.project(w.T_camera_ct(t).apply(phantom().tumour_centre_mm));
    ASSERT_TRUE(tumour_px.has_value());
    EXPECT_GT(tumour_px->x(), 0);
    EXPECT_LT(tumour_px->x(), 768);
    EXPECT_GT(tumour_px->y(), 0);
    EXPECT_LT(tumour_px->y(), 576);
  }
  EXPECT_NEAR(min_depth, 85, 1.0);  // depth 100 +- 15 mm, the sine reaching its ends over 2 min
  EXPECT_NEAR(max_depth, 115, 1.0);
}

TEST(World, BreathingMovesTheLiverCraniocaudallyByItsAmplitude) {
  WorldConfig c = config();
  c.breathing_amplitude_mm = 12;
  c.breathing_period_s = 4;
  const World w(phantom(), c, 0);
  const Eigen::Vector3d p = phantom().tumour_centre_mm;
  const Eigen::Vector3d at_rest = w.T_field_ct(0).apply(p), inhaled = w.T_field_ct(2000 * kMs).apply(p);
  EXPECT_NEAR((inhaled - at_rest).norm(), 12, 1e-9);
  EXPECT_LT(((inhaled - at_rest).normalized() - c.T_field_ct.rotation * Eigen::Vector3d::UnitZ()).norm(), 1e-9);
  EXPECT_LT((w.T_field_ct(4000 * kMs).apply(p) - at_rest).norm(), 1e-9);
  // The scope does not breathe.
  EXPECT_LT(core::translation_distance_mm(w.T_field_camera(0), World(phantom(), config(), 0).T_field_camera(0)), 1e-12);
}

// A path begun later is the same path, later: a run that took longer to set up sees the poses a
// quicker one saw, at the same seconds from its start.
TEST(World, APathBegunLaterIsTheSamePathLater) {
  World w(phantom(), config(), 0);
  const World fresh(phantom(), config(), 0);
  const std::int64_t later = 7300 * kMs;
  w.begin_at(later);
  for (const std::int64_t t : {std::int64_t{0}, 1500 * kMs, 4200 * kMs}) {
    EXPECT_LT(core::translation_distance_mm(w.T_field_camera(later + t), fresh.T_field_camera(t)), 1e-9) << t;
    EXPECT_LT(core::translation_distance_mm(w.T_field_instrument(later + t), fresh.T_field_instrument(t)), 1e-9) << t;
  }
  EXPECT_GT(core::translation_distance_mm(w.T_field_camera(later), fresh.T_field_camera(later)),
            1.0);  // it moves meanwhile
}

// The overlay's error against the truth: none with the truth, and for a hand-eye transform off
// by d across the line of sight, fx d / Z pixels and d millimetres (eq. 4.17), all of it
// the calibration's.
TEST(OverlayTruth, TheTruthHasNoErrorAndAHandEyeShiftIsItsSize) {
  const World w(phantom(), config(), 0);
  const std::int64_t t = 3000 * kMs;
  const Eigen::Vector3d p = phantom().tumour_centre_mm;
  const UnitCalibration truth{w.config().lens, w.config().T_sensor_camera, w.config().T_field_ct};
  const auto none = overlay_error_parts(w, truth, w.T_field_sensor(t), t, t, p);
  ASSERT_TRUE(none.has_value());
  EXPECT_LT(none->total_px, 1e-6);
  EXPECT_LT(none->total_mm, 1e-6);
  EXPECT_LT(none->tracker_px + none->timing_px + none->calibration_px, 1e-6);
  const double d = 1.5;  // mm along the camera's x
  UnitCalibration shifted = truth;
  shifted.T_sensor_camera = truth.T_sensor_camera * core::Pose{Eigen::Quaterniond::Identity(), {d, 0, 0}};
  const auto e = overlay_error_parts(w, shifted, w.T_field_sensor(t), t, t, p);
  ASSERT_TRUE(e.has_value());
  const double z = w.T_camera_ct(t).apply(p).z();
  EXPECT_NEAR(e->total_px, w.config().lens.fx * d / z, 1e-6 * e->total_px + 1e-9);
  EXPECT_NEAR(e->calibration_px, e->total_px, 1e-9);
  EXPECT_LT(e->tracker_px + e->timing_px, 1e-9);
  const Eigen::Vector3d ray = w.T_camera_ct(t).apply(p).normalized();  // d's part across the line of sight
  EXPECT_NEAR(e->total_mm, d * std::sqrt(1 - ray.x() * ray.x()), 1e-6);
  // A frame stamped 40 ms late: the timing part is what the scope moved in 40 ms.
  const auto late = overlay_error_parts(w, truth, w.T_field_sensor(t + 40 * kMs), t + 40 * kMs, t, p);
  ASSERT_TRUE(late.has_value());
  EXPECT_GT(late->timing_px, 0.01);
  EXPECT_NEAR(late->timing_px, late->total_px, 1e-6);
  EXPECT_LT(late->tracker_px + late->calibration_px, 1e-6);
}

// The Aurora emulator moved by the world, read through the real driver on a pty: each sample is
// the world's sensor pose at the sample's host time, within the emulator's jitter (0.2 mm,
// 1 mrad per axis) plus what the clock model's dating error (well under a millisecond) moves it.
TEST(World, TheRealDriverMeasuresTheWorldsSensorPose) {
  const auto& clock = hal::monotonic_clock();
  const World w(phantom(), config(), clock.now_ns());
  EmulatorRig<AuroraEmulator, AuroraEmulatorConfig> rig(
      {.tools = 2, .seed = 3, .motion = [&w](int tool, std::int64_t t) {
         const core::Pose p = w.tool(tool, t);
         return Pose{p.translation_mm, p.rotation};
       }});
  hal::PosixSerialPort port(rig.emulator.port_path());
  emtracker::AuroraTracker tracker(port, clock, {.baud = 921600});
  emtracker::LinkSupervisor sup(tracker, clock);
  ASSERT_TRUE(sup.connect());
  std::array<core::ToolSample, 16> buf;
  int checked = 0;
  double worst_mm = 0;
  const std::int64_t end = clock.now_ns() + 1500 * kMs;
  while (clock.now_ns() < end) {
    const std::size_t n = sup.poll(buf);
    for (std::size_t i = 0; i < n; ++i) {
      if (!buf[i].has_pose() || checked++ < 20) continue;  // the clock model settles over the first frames
      const int tool = buf[i].tool_name() == "0A" ? 0 : 1;
      const core::Pose truth = w.tool(tool, buf[i].t_sample_ns);
      worst_mm = std::max(worst_mm, (buf[i].position_mm - truth.translation_mm).norm());
      EXPECT_LT(buf[i].orientation.angularDistance(truth.rotation), 0.01);
    }
    clock.sleep_for_ns(10 * kMs);
  }
  sup.shutdown();
  EXPECT_GT(checked, 60);
  EXPECT_LT(worst_mm, 1.5);  // 4.3 sigma of 0.35 mm (3-D), plus a 1 ms dating error at ~100 mm/s
}

}  // namespace
}  // namespace lapnav::sim

namespace lapnav::sim {
namespace {

TEST(SimControls, ScriptsParseAndBadOnesAreRefusedByItem) {
  auto steps = parse_input_script("1.5:01,2:0,3.25:1F");
  ASSERT_TRUE(steps) << steps.error().message;
  ASSERT_EQ(steps.value().size(), 3u);
  EXPECT_DOUBLE_EQ(steps.value()[2].at_s, 3.25);
  EXPECT_EQ(steps.value()[2].inputs, 0x1Fu);
  EXPECT_TRUE(parse_input_script("").value().empty());
  for (const char* bad : {"1.5", "x:01", "1:zz", "2:01,1:00", "-1:01", "1:123456789"}) {
    const auto r = parse_input_script(bad);
    ASSERT_FALSE(r) << bad;
    EXPECT_NE(r.error().message.find("input script item"), std::string::npos) << r.error().message;
  }
}

// The simulated foot switch reports each change once, at its time, and nothing in between.
TEST(SimControls, TheFootSwitchReportsEachChangeAtItsTime) {
  const auto& clock = hal::monotonic_clock();
  const std::int64_t t0 = clock.now_ns();
  SimFootSwitch foot(clock, parse_input_script("0.05:01,0.1:00").value(), t0);
  std::array<std::uint8_t, 8> report{};
  std::vector<std::pair<double, std::uint8_t>> got;
  while (clock.now_ns() - t0 < 200 * kMs)
    if (foot.read(report, 10) > 0) got.emplace_back(static_cast<double>(clock.now_ns() - t0) / 1e6, report[0]);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].second, 0x01);
  EXPECT_EQ(got[1].second, 0x00);
  EXPECT_NEAR(got[0].first, 50, 5);
  EXPECT_NEAR(got[1].first, 100, 5);
  SimGpio gpio(clock, parse_input_script("0:02,1000:00").value(), t0);
  std::uint32_t bits = 0;
  ASSERT_TRUE(gpio.read_inputs(bits));
  EXPECT_EQ(bits, 0x02u);
  ASSERT_TRUE(gpio.write_outputs(0x04));
  ASSERT_EQ(gpio.outputs().size(), 1u);
  EXPECT_EQ(gpio.outputs()[0].bits, 0x04u);
}

}  // namespace
}  // namespace lapnav::sim
