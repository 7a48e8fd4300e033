// The time and filter code on real tracker recordings (../shared/data/tracking, SOURCES.md section 3):
// PLUS sequence files with frame numbers and host timestamps, and IGSTK's Aurora 5-DOF pivot
// recording. There is no truth here, so the checks are of consistency: the clock model never
// places a measurement after its arrival and is smoother than the arrivals; the filter never
// gates plausible hand motion and its innovations are of the size its noise model predicts.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "lapnav/core/filter/pose_filter.hpp"
#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/core/time/clock_alignment.hpp"
#include "lapnav/io/plus_sequence.hpp"

namespace lapnav {
namespace {

const std::filesystem::path kPlus = std::filesystem::path(LAPNAV_SHARED_DATA) / "tracking/plus_sequences";
const std::filesystem::path kPivot =
    std::filesystem::path(LAPNAV_SHARED_DATA) / "tracking/igstk_pivot_calibration/PivotCalibration.txt";

#define REQUIRE_DATA(path) \
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "needs the data set " << (path)

io::PlusSequence load(const std::string& name) {
  auto r = io::read_plus_sequence(kPlus / name);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  return r.ok() ? r.value() : io::PlusSequence{};
}

std::int64_t to_ns(double s) { return std::llround(s * 1e9); }

TEST(PlusSequence, ReadsEveryRecording) {
  REQUIRE_DATA(kPlus);
  const struct {
    const char* file;
    std::size_t frames;
    const char* tool;
  } files[] = {{"EightLandmarkPointsTrackedForPhantomRegistration.igs.mha", 1000, "StylusToTracker"},
               {"WaterTankBottomTranslationTrackerBuffer-trimmed.igs.mha", 801, "ProbeToTracker"},
               {"ReferenceToRASCalibration.igs.mha", 93, "ReferenceToTracker"},
               {"TransformInterpolationTest.igs.mha", 500, "ProbeToTracker"},
               {"TimestampFilteringTest.igs.mha", 500, "IdentityToIdentity"},
               {"Prostate10_tracker.igs.mha", 10, "ToolToTracker"}};
  for (const auto& f : files) {
    const io::PlusSequence s = load(f.file);
    EXPECT_EQ(s.frames.size(), f.frames) << f.file;
    for (const auto& frame : s.frames) {
      ASSERT_TRUE(frame.timestamp_s.has_value()) << f.file;
      ASSERT_EQ(frame.transforms.count(f.tool), 1u) << f.file;
    }
  }
  // SOURCES.md: one INVALID status in TransformInterpolationTest.
  int invalid = 0;
  for (const auto& frame : load("TransformInterpolationTest.igs.mha").frames)
    invalid += !frame.transforms.at("ProbeToTracker").valid;
  EXPECT_EQ(invalid, 1);
}

TEST(PlusSequence, BadFilesGetTheLineAndTheField) {
  const auto dir = std::filesystem::temp_directory_path() / "lapnav_plus_test";
  std::filesystem::create_directories(dir);
  const auto path = dir / "bad.mha";
  std::ofstream(path) << "ObjectType = Image\nSeq_Frame0000_ProbeToTrackerTransform = 1 0 0 0 0 1 0 0 0 0 1\n";
  const auto r = io::read_plus_sequence(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("bad.mha:2: ProbeToTrackerTransform: expected 16 numbers"), std::string::npos)
      << r.error().message;
  std::ofstream(path)
      << "ObjectType = Image\nSeq_Frame0000_ProbeToTrackerTransform = 2 0 0 0 0 2 0 0 0 0 2 0 0 0 0 1\n";
  EXPECT_NE(io::read_plus_sequence(path).error().message.find("not orthonormal"), std::string::npos);
  EXPECT_FALSE(io::read_plus_sequence(dir / "absent.mha").ok());
  // Found by fuzz_text_inputs: a frame field without its '_', and an index that would
  // allocate gigabytes.
  std::ofstream(path) << "ObjectType = Image\nSeq_Frame12 = 1\n";
  EXPECT_NE(io::read_plus_sequence(path).error().message.find("has no frame number"), std::string::npos);
  std::ofstream(path) << "ObjectType = Image\nSeq_Frame999999999_Timestamp = 1\n";
  EXPECT_NE(io::read_plus_sequence(path).error().message.find("beyond 10^6 frames"), std::string::npos);
  std::filesystem::remove_all(dir);
}

struct ClockStats {
  double raw_jitter_ms = 0, mapped_jitter_ms = 0;  // RMS about the best straight line
  int after_arrival = 0, non_monotonic = 0;
  core::ClockAlignmentCounters counters;
};

double line_residual_rms_ms(const std::vector<double>& x, const std::vector<double>& y) {
  const double n = static_cast<double>(x.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) sx += x[i], sy += y[i], sxx += x[i] * x[i], sxy += x[i] * y[i];
  const double b = (n * sxy - sx * sy) / (n * sxx - sx * sx), a = (sy - b * sx) / n;
  double e = 0;
  for (std::size_t i = 0; i < x.size(); ++i) e += std::pow(y[i] - a - b * x[i], 2);
  return std::sqrt(e / n) * 1e3;
}

ClockStats align(const io::PlusSequence& s, double nominal_hz) {
  core::ClockAlignmentConfig c;
  c.nominal_tick_hz = nominal_hz;
  c.max_rate_error = 0.02;
  core::ClockAlignment clock(c);
  ClockStats st;
  std::vector<double> x, raw, mapped;
  std::int64_t previous = INT64_MIN;
  for (const auto& f : s.frames) {
    const std::int64_t arrival = to_ns(*f.unfiltered_timestamp_s);
    const core::ClockMapping m = clock.add(*f.frame_number, arrival);
    st.after_arrival += m.t_sample_ns > arrival;
    st.non_monotonic += m.t_sample_ns <= previous;
    previous = m.t_sample_ns;
    x.push_back(static_cast<double>(*f.frame_number));
    raw.push_back(*f.unfiltered_timestamp_s - *s.frames[0].unfiltered_timestamp_s);
    mapped.push_back(static_cast<double>(m.t_sample_ns - to_ns(*s.frames[0].unfiltered_timestamp_s)) * 1e-9);
  }
  st.raw_jitter_ms = line_residual_rms_ms(x, raw);
  st.mapped_jitter_ms = line_residual_rms_ms(x, mapped);
  st.counters = clock.counters();
  return st;
}

TEST(ClockAlignmentOnRecordings, TimestampFilteringTest) {
  REQUIRE_DATA(kPlus);
  // PlusLibData does not record the device's rate; 56 Hz is frames over duration.
  const ClockStats st = align(load("TimestampFilteringTest.igs.mha"), 56.0);
  EXPECT_EQ(st.after_arrival, 0);  // never measured after it arrived
  EXPECT_EQ(st.non_monotonic, 0);
  // Arrivals scatter 15.8 ms RMS about a straight line; the mapped times follow the device
  // clock instead (what is left is the fit following drift over the window).
  EXPECT_NEAR(st.raw_jitter_ms, 15.8, 0.1);
  EXPECT_LT(st.mapped_jitter_ms, 0.2 * st.raw_jitter_ms);
  // Deliveries up to 70 ms late are in this file: flagged and counted, none dropped.
  EXPECT_GT(st.counters.suspect_late, 0u);
  EXPECT_EQ(st.counters.samples, 500u);
  EXPECT_EQ(st.counters.restarts, 0u);
}

TEST(ClockAlignmentOnRecordings, InterpolationTestAt100Hz) {
  REQUIRE_DATA(kPlus);
  const ClockStats st = align(load("TransformInterpolationTest.igs.mha"), 100.0);
  EXPECT_EQ(st.after_arrival, 0);
  EXPECT_EQ(st.non_monotonic, 0);
  EXPECT_LT(st.mapped_jitter_ms, 0.5 * st.raw_jitter_ms);
  EXPECT_EQ(st.counters.suspect_late + st.counters.suspect_early, 0u);
}

TEST(ClockAlignmentOnRecordings, WaterTankCounterIsNotAClock) {
  REQUIRE_DATA(kPlus);
  // Its FrameNumber does not advance at a steady rate (the arrivals scatter ~90 ms about any
  // line): the fitted rate is refused and counted, and nothing is placed after its arrival.
  const ClockStats st = align(load("WaterTankBottomTranslationTrackerBuffer-trimmed.igs.mha"), 45.4);
  EXPECT_EQ(st.after_arrival, 0);
  EXPECT_GT(st.counters.rate_rejected, 0u);
  EXPECT_GT(st.counters.suspect_late + st.counters.suspect_early, 0u);
}

struct FilterStats {
  std::uint64_t samples = 0, rejected = 0, reacquired = 0, accepted = 0;
  double mean_nis_p = 0, mean_nis_r = 0, rms_from_raw_mm = 0;
};

FilterStats filter_run(const std::vector<core::ToolSample>& samples, core::PoseFilterConfig cfg) {
  core::PoseFilter f(cfg);
  FilterStats st;
  double dev = 0;
  for (const auto& smp : samples) {
    if (f.update(smp) == core::UpdateOutcome::accepted) {
      st.mean_nis_p += f.last_innovation().position_nis / f.last_innovation().position_dof;
      st.mean_nis_r += f.last_innovation().rotation_nis / f.last_innovation().rotation_dof;
    }
    if (smp.has_pose()) dev += (f.state().T_field_sensor.translation_mm - smp.position_mm).squaredNorm(), ++st.samples;
  }
  st.rejected = f.counters().rejected_gate;
  st.reacquired = f.counters().reinit_after_rejections;
  st.accepted = f.counters().accepted;
  st.mean_nis_p /= static_cast<double>(st.accepted);
  st.mean_nis_r /= static_cast<double>(st.accepted);
  st.rms_from_raw_mm = std::sqrt(dev / static_cast<double>(st.samples));
  return st;
}

// Hand motion: still for a while, then fast (the stylus reaches 680 mm/s between 15 Hz
// samples). A move that starts between two samples cannot be told from a distortion spike by
// its first sample; the second confirms it and the filter re-acquires with the two-point
// velocity. So on real motion every gated sample must be such an onset (or a lone outlier the
// next sample contradicts), the track must stay on the measurements, and the innovations must
// be no larger than the model predicts.
void expect_follows_real_motion(const FilterStats& st, double max_rejected_fraction, std::uint64_t max_lone = 1) {
  EXPECT_LE(static_cast<double>(st.rejected), max_rejected_fraction * static_cast<double>(st.samples));
  EXPECT_LE(st.rejected, st.reacquired + max_lone);  // gated samples that were not a move's onset
  EXPECT_LT(st.rms_from_raw_mm, 1.0);
  EXPECT_LT(st.mean_nis_p, 1.0);  // per degree of freedom
  EXPECT_LT(st.mean_nis_r, 1.0);
}

TEST(FilterOnRecordings, PlusToolMotion) {
  REQUIRE_DATA(kPlus);
  for (auto [file, tool, fraction] :
       {std::tuple{"EightLandmarkPointsTrackedForPhantomRegistration.igs.mha", "StylusToTracker", 0.025},
        std::tuple{"EightLandmarkPointsTrackedForPhantomRegistration.igs.mha", "ReferenceToTracker", 0.01},
        std::tuple{"WaterTankBottomTranslationTrackerBuffer-trimmed.igs.mha", "ProbeToTracker", 0.01},
        std::tuple{"TransformInterpolationTest.igs.mha", "ProbeToTracker", 0.01}}) {
    SCOPED_TRACE(std::string(file) + " " + tool);
    const io::PlusSequence seq = load(file);
    std::vector<core::ToolSample> samples;
    for (const auto& frame : seq.frames) {
      const auto& tr = frame.transforms.at(tool);
      core::ToolSample smp;
      smp.t_sample_ns = to_ns(*frame.timestamp_s);
      smp.status = tr.valid ? core::ToolStatus::ok : core::ToolStatus::missing;
      smp.has_position = smp.has_orientation = true;
      smp.position_mm = tr.pose.translation_mm;
      smp.orientation = tr.pose.rotation;
      samples.push_back(smp);
    }
    core::PoseFilterConfig cfg;
    cfg.nominal_rate_hz =
        static_cast<double>(seq.frames.size() - 1) / (*seq.frames.back().timestamp_s - *seq.frames.front().timestamp_s);
    const FilterStats st = filter_run(samples, cfg);
    cfg.learn_noise = false;
    EXPECT_LE(st.rejected, filter_run(samples, cfg).rejected);  // the noise it learns gates no more
    expect_follows_real_motion(st, fraction);
  }
}

TEST(FilterOnRecordings, AuroraFiveDofPivoting) {
  REQUIRE_DATA(kPivot);
  // "i: unix_time x y z q0 qx qy qz", host times with Windows' 15.6 ms tick.
  std::ifstream in(kPivot);
  std::string line;
  std::vector<core::ToolSample> samples;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string index;
    double t, x, y, z, q0, qx, qy, qz;
    ASSERT_TRUE(ls >> index >> t >> x >> y >> z >> q0 >> qx >> qy >> qz) << line;
    core::ToolSample s;
    s.t_sample_ns = to_ns(t - 1132604754.0);
    s.status = core::ToolStatus::ok;
    s.has_position = s.has_orientation = true;
    s.position_mm = {x, y, z};
    s.orientation = Eigen::Quaterniond(q0, qx, qy, qz).normalized();
    samples.push_back(s);
  }
  ASSERT_EQ(samples.size(), 190u);
  core::PoseFilterConfig cfg;
  cfg.five_dof = true;
  cfg.nominal_rate_hz = 190 / 6.64;
  const FilterStats st = filter_run(samples, cfg);
  core::PoseFilterConfig fixed = cfg;
  fixed.learn_noise = false;
  EXPECT_LE(st.rejected, filter_run(samples, fixed).rejected);
  // Its host timestamps step in Windows' 15.6 ms ticks, half a sample period: two samples
  // whose stamps are that far off look like outliers.
  expect_follows_real_motion(st, 0.025, 2);
  // The output keeps NDI's 5-DOF convention.
  core::PoseFilter f(cfg);
  for (const auto& s : samples) {
    (void)f.update(s);
    EXPECT_NEAR(f.state().T_field_sensor.rotation.z(), 0.0, 1e-9);
  }
}

}  // namespace
}  // namespace lapnav
