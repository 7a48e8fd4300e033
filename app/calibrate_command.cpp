// lapnav calibrate camera | handeye | pivot | temporal: the OR technician's calibrations, each printing
// its figures and what they mean, and writing a file the unit reads.
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "commands.hpp"
#include "lapnav/appliance/calibration_session.hpp"
#include "lapnav/appliance/camera_views.hpp"
#include "lapnav/appliance/result_files.hpp"
#include "lapnav/appliance/video_source.hpp"
#include "lapnav/core/calib/camera_calibration.hpp"
#include "lapnav/core/calib/charuco.hpp"
#include "lapnav/core/calib/hand_eye.hpp"
#include "lapnav/core/calib/hand_eye_images.hpp"
#include "lapnav/core/calib/pivot_calibration.hpp"
#include "lapnav/core/calib/target_detection.hpp"
#include "lapnav/core/calib/temporal_calibration.hpp"
#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/io/camera_file.hpp"
#include "lapnav/io/pose_stream.hpp"

namespace lapnav::app {
namespace {

namespace fs = std::filesystem;

constexpr std::string_view kCommand = "calibrate";

struct CameraOptions {
  std::string images, pattern, out, model = "standard";
  double max_blur = 0.25;
  LiveOptions live;  // --device
};

void print_camera_report(const core::calib::CameraCalibration& c) {
  std::printf(
      "\nRMS reprojection error %.3f px over %zu views: how far the fitted camera puts a feature from\n"
      "where it was seen (on a sharp, well-lit pattern 0.1-0.5 px is usual)\n",
      c.rms_px, c.view_names.size());
  for (const auto& p : c.parameters) std::printf("  %-3s %12.6g +- %.3g\n", p.name.c_str(), p.value, p.sd);
  std::printf("(+- one standard deviation; fx fy cx cy in pixels; %s)\n\nviews:\n",
              c.model == core::calib::LensModel::fisheye ? "k1..k4 the fisheye's terms in the ray angle theta"
                                                         : "k, p the lens distortion, eq. 4.4");
  for (std::size_t i = 0; i < c.view_names.size(); ++i)
    std::printf("  %-28s %.3f px, tilted %.0f deg\n", c.view_names[i].c_str(), c.view_rms_px[i], c.view_tilt_deg[i]);
  std::printf("\ncoverage: features seen per cell of the image (. none), %.0f %% of cells\n",
              100 * c.coverage_fraction);
  for (int r = 0; r < c.coverage_rows; ++r) {
    std::printf("  ");
    for (int k = 0; k < c.coverage_cols; ++k) {
      const int n = c.coverage[static_cast<std::size_t>(r * c.coverage_cols + k)];
      std::printf("%4s", n == 0 ? "." : std::to_string(n).c_str());
    }
    std::printf("\n");
  }
  const double beyond = core::beyond_the_image(c.camera), radius = core::invertible_radius(c.camera, beyond);
  if (radius < beyond)
    std::printf(
        "\nthe lens model inverts only out to %.0f px from the principal point; the farthest corner is %.0f px away\n",
        radius * c.camera.fx, beyond / 1.5 * c.camera.fx);
  else
    std::printf("\nthe lens model inverts across the whole image\n");
  if (c.warnings.empty()) std::printf("\nno warnings\n");
  for (const auto& w : c.warnings) std::printf("\nwarning: %s\n", w.c_str());
}

int run_camera(const CameraOptions& o) {
  if (o.images.empty() == o.live.device.empty()) return fail(kCommand, "camera: give --images DIR or --device URI");
  auto pattern = core::calib::parse_pattern(o.pattern);
  if (!pattern) return fail(kCommand, pattern.error().message);
  if (pattern.value().kind == core::calib::PatternKind::charuco && !core::calib::charuco_available())
    return fail(
        kCommand,
        "--pattern " + o.pattern +
            ": this build has no ChArUco support (OpenCV's contrib aruco, libopencv-contrib-dev, was not found)");
  if (auto why = unwritable(o.out)) return fail(kCommand, *why);
  LiveOptions live = o.live;
  live.max_blur = o.max_blur;
  auto collected = o.images.empty() ? views_from_device(live, pattern.value())
                                    : views_from_images(o.images, pattern.value(), o.max_blur);
  if (!collected) return fail(kCommand, collected.error().message);
  if (stop_requested()) return fail(kCommand, "interrupted; nothing written");
  const auto model = o.model == "rational"  ? core::calib::LensModel::rational
                     : o.model == "fisheye" ? core::calib::LensModel::fisheye
                                            : core::calib::LensModel::standard;
  const auto& c0 = collected.value();
  auto c = core::calib::calibrate_camera(c0.views, c0.width, c0.height, {.model = model});
  if (!c) return fail(kCommand, c.error().message);
  print_camera_report(c.value());
  if (auto s = io::write_camera_calibration(o.out, c.value(), {core::calib::describe(pattern.value()), utc_now()}); !s)
    return fail(kCommand, s.error().message);
  std::printf("\nwrote %s\n", o.out.c_str());
  return 0;
}

struct PivotOptions {
  std::string in, out, tool;
  double inlier_mm = 2.0;
};

int run_pivot(const PivotOptions& o) {
  auto read = read_tool_poses(o.in, o.tool);
  if (!read) return fail(kCommand, read.error().message);
  if (auto why = unwritable(o.out)) return fail(kCommand, *why);
  const std::string& tool = read.value().tool;
  std::vector<core::Pose> poses;
  for (const auto& p : read.value().poses) poses.push_back(p.pose);
  const bool every_qz_zero = read.value().every_qz_zero;
  // NDI reports a 5-DOF sensor's orientation with qz = 0 (the roll is not measured).
  const bool five_dof = every_qz_zero;
  if (five_dof) std::printf("5-DOF readings (qz = 0 throughout): the tip is solved along the coil axis\n");
  auto c = core::calib::calibrate_pivot(poses, {.five_dof = five_dof, .inlier_mm = o.inlier_mm});
  if (!c) return fail(kCommand, o.in + ": " + c.error().message);
  const auto& r = c.value();
  std::printf("tool %s: tip %.2f %.2f %.2f mm in the sensor's frame, +- %.2f %.2f %.2f (one sd)\n", tool.c_str(),
              r.tip_mm.x(), r.tip_mm.y(), r.tip_mm.z(), r.tip_sd_mm.x(), r.tip_sd_mm.y(), r.tip_sd_mm.z());
  std::printf("pivot point %.2f %.2f %.2f mm in the field\n", r.pivot_mm.x(), r.pivot_mm.y(), r.pivot_mm.z());
  std::printf("RMS %.2f mm over %zu of %zu samples: how far each sample puts the tip from the common pivot point\n",
              r.rms_mm, r.inliers, poses.size());
  if (r.outliers > 0)
    std::printf("%zu samples set aside: their tip was more than %.1f mm off (slipped?)\n", r.outliers, o.inlier_mm);
  std::printf("swing spread %.1f deg RMS in its least-spread direction\n", r.spread_deg);
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "tool" << YAML::Value << tool;
  emit_vector(y, "tip_mm", r.tip_mm);
  emit_vector(y, "tip_sd_mm", r.tip_sd_mm);
  emit_vector(y, "pivot_mm", r.pivot_mm);
  y << YAML::Key << "five_dof" << YAML::Value << five_dof << YAML::Key << "rms_mm" << YAML::Value << r.rms_mm;
  y << YAML::Key << "spread_deg" << YAML::Value << r.spread_deg << YAML::Key << "samples" << YAML::Value
    << poses.size();
  y << YAML::Key << "inliers" << YAML::Value << r.inliers << YAML::Key << "calibrated_at" << YAML::Value << utc_now();
  y << YAML::EndMap;
  if (auto why = write_result(o.out, y)) return fail(kCommand, *why);
  return 0;
}

// Either a pairs file, or a session folder with the pattern and the calibrated lens.
struct SessionOptions {
  std::string dir, pattern, intrinsics, tool;
};

core::Result<Session> open_session(const SessionOptions& o) {
  if (o.pattern.empty() || o.intrinsics.empty())
    return core::invalid("--session needs --pattern and --intrinsics (the camera file)");
  auto pattern = core::calib::parse_pattern(o.pattern);
  if (!pattern) return pattern.error();
  return read_session(o.dir, pattern.value(), o.intrinsics, o.tool);
}

struct HandEyeOptions {
  std::string poses, out;
  SessionOptions session;
  double offset_ms = 0;
  core::calib::HandEyeNoise noise;
  bool refine_on_images = false;
  double pixel_sd = 0.2;
};

int run_hand_eye(const HandEyeOptions& o) {
  if (o.poses.empty() == o.session.dir.empty()) return fail(kCommand, "give either --poses or --session");
  if (o.refine_on_images && o.session.dir.empty())
    return fail(kCommand, "--refine-on-images needs --session (the features come from its frames)");
  SessionStations all;
  core::CameraModel lens;
  if (!o.poses.empty()) {
    auto pairs = read_pairs(o.poses);
    if (!pairs) return fail(kCommand, pairs.error().message);
    all.poses = std::move(pairs.value());
  } else {
    auto session = open_session(o.session);
    if (!session) return fail(kCommand, session.error().message);
    all = session_stations(session.value(), o.offset_ms);
    lens = session.value().lens;
  }
  const std::string source = o.poses.empty() ? o.session.dir : o.poses;
  if (auto why = unwritable(o.out)) return fail(kCommand, *why);
  const core::calib::HandEyeOptions options{.noise = o.noise};
  auto c = core::calib::calibrate_hand_eye(all.poses, options);
  if (!c) return fail(kCommand, source + ": " + c.error().message);
  auto& r = c.value();
  std::printf("%zu stations, %zu pairs that turn at least %.0f deg\n", all.poses.size(), r.pairs,
              options.min_pair_rotation_deg);
  std::printf("their rotation axes spread %.0f deg (0: all about one axis, 90: about every direction alike)\n",
              r.axis_spread_deg);
  if (r.axis_spread_deg < 20)
    std::printf(
        "warning: the motions turn mostly about one axis; add stations turned about the sensor's (%.2f %.2f %.2f)\n",
        r.least_turned_axis.x(), r.least_turned_axis.y(), r.least_turned_axis.z());
  double reprojection_rms_px = -1;
  if (o.refine_on_images) {
    std::vector<core::calib::HandEyeImageStation> kept;
    for (std::size_t i = 0; i < all.images.size(); ++i)
      if (std::find(r.set_aside.begin(), r.set_aside.end(), i) == r.set_aside.end()) kept.push_back(all.images[i]);
    auto refined = core::calib::refine_hand_eye_on_images(
        kept, lens, r.T_sensor_camera, r.T_field_target,
        {.pixel_sd = o.pixel_sd, .tracker_mm = o.noise.tracker_mm, .tracker_deg = o.noise.tracker_deg});
    if (!refined) return fail(kCommand, source + ": " + refined.error().message);
    const auto& f = refined.value();
    std::printf(
        "refined on the features' reprojection: %.3f px RMS, the readings moved %.2f mm RMS; X moved %.3f deg, %.2f "
        "mm\n",
        f.reprojection_rms_px, f.tracker_correction_rms_mm,
        core::rotation_distance_rad(f.T_sensor_camera, r.T_sensor_camera) * 180 / std::numbers::pi,
        core::translation_distance_mm(f.T_sensor_camera, r.T_sensor_camera));
    r.T_sensor_camera = f.T_sensor_camera, r.T_field_target = f.T_field_target;
    r.rotation_sd_deg = f.rotation_sd_deg, r.translation_sd_mm = f.translation_sd_mm;
    reprojection_rms_px = f.reprojection_rms_px;
  }
  const core::Pose x{core::canonical(r.T_sensor_camera.rotation), r.T_sensor_camera.translation_mm};
  std::printf("closed forms (for comparison):\n");
  const std::pair<const char*, core::calib::HandEyeMethod> methods[] = {
      {"Tsai-Lenz", core::calib::HandEyeMethod::tsai_lenz},
      {"Park-Martin", core::calib::HandEyeMethod::park_martin},
      {"Daniilidis", core::calib::HandEyeMethod::daniilidis}};
  for (const auto& [name, m] : methods)
    if (auto cf = core::calib::solve_hand_eye(all.poses, m, options); cf)
      std::printf("  %-12s %.2f deg and %.2f mm from the result\n", name,
                  core::rotation_distance_rad(cf.value(), x) * 180 / std::numbers::pi,
                  core::translation_distance_mm(cf.value(), x));
  std::printf("T_sensor_camera: translation %.2f %.2f %.2f mm, rotation (w x y z) %.6f %.6f %.6f %.6f\n",
              x.translation_mm.x(), x.translation_mm.y(), x.translation_mm.z(), x.rotation.w(), x.rotation.x(),
              x.rotation.y(), x.rotation.z());
  std::printf("uncertainty (%s, one sd): %.3f deg, %.2f %.2f %.2f mm\n",
              o.refine_on_images ? "from the image fit's information" : "bootstrap", r.rotation_sd_deg,
              r.translation_sd_mm.x(), r.translation_sd_mm.y(), r.translation_sd_mm.z());
  std::printf(
      "closure RMS %.2f mm, %.3f deg%s: how far the target, seen through each station, lands from where the others put "
      "it\n",
      r.closure_rms_mm, r.closure_rms_deg,
      o.refine_on_images ? " (of the closure fit the image fit started from)" : "");
  for (std::size_t i : r.set_aside)
    std::printf("station %zu set aside: it closes %.1f mm, %.2f deg off\n", i + 1, r.closure_mm[i], r.closure_deg[i]);
  YAML::Emitter y;
  y << YAML::BeginMap;
  emit_pose(y, "T_sensor_camera", x);
  y << YAML::Key << "rotation_sd_deg" << YAML::Value << r.rotation_sd_deg;
  y << YAML::Key << "translation_sd_mm" << YAML::Value << YAML::Flow << YAML::BeginSeq << r.translation_sd_mm.x()
    << r.translation_sd_mm.y() << r.translation_sd_mm.z() << YAML::EndSeq;
  emit_pose(y, "T_field_target", r.T_field_target);
  y << YAML::Key << "closure_rms_mm" << YAML::Value << r.closure_rms_mm << YAML::Key << "closure_rms_deg" << YAML::Value
    << r.closure_rms_deg;
  if (o.refine_on_images) y << YAML::Key << "reprojection_rms_px" << YAML::Value << reprojection_rms_px;
  y << YAML::Key << "refined_on" << YAML::Value << (o.refine_on_images ? "images" : "closures");
  y << YAML::Key << "stations" << YAML::Value << all.poses.size();
  y << YAML::Key << "set_aside" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (std::size_t i : r.set_aside) y << i + 1;
  y << YAML::EndSeq << YAML::Key << "calibrated_at" << YAML::Value << utc_now() << YAML::EndMap;
  if (auto why = write_result(o.out, y)) return fail(kCommand, *why);
  return 0;
}

struct TemporalOptions {
  std::string tracker, camera, out;
  SessionOptions session;
  double max_offset_ms = 250;
};

int run_temporal(const TemporalOptions& o) {
  const bool files = !o.tracker.empty() || !o.camera.empty();
  if (files == !o.session.dir.empty() || (files && (o.tracker.empty() || o.camera.empty())))
    return fail(kCommand, "give either --tracker and --camera, or --session");
  Session s;
  if (files) {
    auto tracker = read_tool_poses(o.tracker, o.session.tool);
    if (!tracker) return fail(kCommand, tracker.error().message);
    auto camera = read_camera_poses(o.camera);
    if (!camera) return fail(kCommand, camera.error().message);
    s = {tracker.value().tool, std::move(tracker.value().poses), std::move(camera.value())};
  } else {
    auto session = open_session(o.session);
    if (!session) return fail(kCommand, session.error().message);
    s = std::move(session.value());
  }
  if (auto why = unwritable(o.out)) return fail(kCommand, *why);
  std::printf("tracker: %zu poses of tool %s; camera: %zu target poses\n", s.tracker.size(), s.tool.c_str(),
              s.target.size());
  auto c = core::calib::calibrate_temporal(s.tracker, s.target, {.max_offset_ms = o.max_offset_ms});
  if (!c) return fail(kCommand, c.error().message);
  const auto& r = c.value();
  std::printf("offset %+.2f ms +- %.2f (one sd): a frame captured at t shows the tracker's pose at t %+.2f ms\n",
              r.offset_ms, r.sd_ms, r.offset_ms);
  std::printf("correlation of the two angular-speed signals %.3f over %.1f s\n", r.correlation, r.overlap_s);
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "video_to_tracker_offset_ms" << YAML::Value << r.offset_ms;
  y << YAML::Key << "offset_sd_ms" << YAML::Value << r.sd_ms << YAML::Key << "correlation" << YAML::Value
    << r.correlation;
  y << YAML::Key << "tool" << YAML::Value << s.tool << YAML::Key << "calibrated_at" << YAML::Value << utc_now();
  y << YAML::EndMap;
  if (auto why = write_result(o.out, y)) return fail(kCommand, *why);
  return 0;
}

}  // namespace

Command add_calibrate_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "calibrate", "calibrate the camera, its sensor (hand-eye), a pointer (pivot) or the video timing");
  cmd->require_subcommand(1);
  auto cam = std::make_shared<CameraOptions>();
  CLI::App* camera = cmd->add_subcommand("camera", "intrinsics and lens distortion from images of a pattern");
  auto* images = camera->add_option("--images", cam->images, "a folder of images of the pattern");
  auto* device =
      camera->add_option("--device", cam->live.device, std::string("live from a capture device: ") + kVideoDeviceHelp);
  images->excludes(device);
  camera->add_option("--views", cam->live.views, "--device: views to take")->check(CLI::Range(3, 200));
  camera->add_option("--size", cam->live.size, "--device: WIDTHxHEIGHT");
  camera->add_option("--format", cam->live.format, "--device: four-character code (YUYV, UYVY, NV12, RGB3, BGR3)");
  camera->add_option("--fps", cam->live.fps, "--device: frames per second")->check(CLI::PositiveNumber);
  camera->add_option("--timeout-s", cam->live.timeout_s, "--device: give up after this long")
      ->check(CLI::PositiveNumber);
  camera->add_option("--save-views", cam->live.save_dir,
                     "--device: write the views taken here as PNGs (for --images later)");
  camera->add_option("--preview", cam->live.preview,
                     "--device: keep this PNG showing the guidance (frame, coverage, what to do)");
  camera
      ->add_option("--pattern", cam->pattern,
                   "chessboard:COLSxROWS:SQUARE_MM, circles:COLSxROWS:SPACING_MM or "
                   "charuco:COLSxROWS:SQUARE_MM:MARKER_MM[:DICT]")
      ->required();
  camera->add_option("--out", cam->out, "the calibration file to write (OpenCV YAML)")->required();
  camera
      ->add_option("--model", cam->model,
                   "standard (k1 k2 p1 p2 k3), rational (+ k4 k5 k6) or fisheye (equidistant, k1..k4)")
      ->check(CLI::IsMember({"standard", "rational", "fisheye"}));
  camera->add_option("--max-blur", cam->max_blur, "the widest edge accepted, as a fraction of a square")
      ->check(CLI::PositiveNumber);
  auto piv = std::make_shared<PivotOptions>();
  CLI::App* pivot = cmd->add_subcommand("pivot", "a pointer's tip offset from pivoting samples");
  pivot->add_option("--in", piv->in, "samples as `lapnav track` writes them (CSV)")->required();
  pivot->add_option("--out", piv->out, "the pointer file to write (YAML)")->required();
  pivot->add_option("--tool", piv->tool, "the tool to calibrate when the file holds several");
  pivot->add_option("--inlier-mm", piv->inlier_mm, "a sample whose tip is farther off is set aside")
      ->check(CLI::PositiveNumber);
  auto he = std::make_shared<HandEyeOptions>();
  CLI::App* handeye =
      cmd->add_subcommand("handeye", "the camera's pose on its sensor (T_sensor_camera) from station pairs");
  handeye->add_option("--poses", he->poses, "pairs.csv: T_field_sensor and T_camera_target per station");
  handeye->add_option("--session", he->session.dir, "a session folder (frames.csv, frame_*.png, tracker.csv)");
  handeye->add_option("--pattern", he->session.pattern, "the session's pattern, e.g. chessboard:9x6:25");
  handeye->add_option("--intrinsics", he->session.intrinsics, "the session camera's calibration file");
  handeye->add_option("--tool", he->session.tool, "the laparoscope sensor's tool when tracker.csv holds several");
  handeye->add_option("--offset-ms", he->offset_ms, "the temporal calibration's video-to-tracker offset");
  handeye->add_flag("--refine-on-images", he->refine_on_images,
                    "--session: refine on the target's reprojection error in every frame (maximum likelihood)");
  handeye->add_option("--pixel-sd", he->pixel_sd, "--refine-on-images: a feature's detection noise, px")
      ->check(CLI::PositiveNumber);
  handeye->add_option("--out", he->out, "the hand-eye file to write (YAML)")->required();
  handeye->add_option("--tracker-noise-mm", he->noise.tracker_mm, "the tracker's position noise (1 sd)")
      ->check(CLI::PositiveNumber);
  handeye->add_option("--tracker-noise-deg", he->noise.tracker_deg, "the tracker's angular noise (1 sd)")
      ->check(CLI::PositiveNumber);
  handeye->add_option("--camera-noise-mm", he->noise.camera_mm, "the target pose's position noise (1 sd)")
      ->check(CLI::PositiveNumber);
  handeye->add_option("--camera-noise-deg", he->noise.camera_deg, "the target pose's angular noise (1 sd)")
      ->check(CLI::PositiveNumber);
  auto tmp = std::make_shared<TemporalOptions>();
  CLI::App* temporal = cmd->add_subcommand("temporal", "the offset between tracker time and video time");
  temporal->add_option("--tracker", tmp->tracker, "the laparoscope sensor's poses as `lapnav track` writes them (CSV)");
  temporal->add_option("--tool", tmp->session.tool, "the sensor's tool when the file holds several");
  temporal->add_option("--camera", tmp->camera,
                       "camera_poses.csv: t_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz (the target per frame)");
  temporal->add_option("--session", tmp->session.dir, "a session folder (frames.csv, frame_*.png, tracker.csv)");
  temporal->add_option("--pattern", tmp->session.pattern, "the session's pattern");
  temporal->add_option("--intrinsics", tmp->session.intrinsics, "the session camera's calibration file");
  temporal->add_option("--out", tmp->out, "the temporal calibration file to write (YAML)")->required();
  temporal->add_option("--max-offset-ms", tmp->max_offset_ms, "search within +- this")->check(CLI::PositiveNumber);
  return [cmd, camera, handeye, temporal, cam, piv, he, tmp] {
    if (cmd->got_subcommand(camera)) return run_camera(*cam);
    if (cmd->got_subcommand(handeye)) return run_hand_eye(*he);
    if (cmd->got_subcommand(temporal)) return run_temporal(*tmp);
    return run_pivot(*piv);
  };
}

}  // namespace lapnav::app
