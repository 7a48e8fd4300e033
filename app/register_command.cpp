// lapnav register (thesis sec. 4.5.1): the CT to the tracker's field from paired
// fiducials, with FRE, each fiducial's residual and leave-one-out error, and the predicted TRE
// at the targets, printed with what they mean and written to a YAML file. The fiducials in the
// field come from a list, or are digitised from a pointer's pose stream: each still window is
// one fiducial, touched in the CT list's order.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "commands.hpp"
#include "lapnav/appliance/calibration_session.hpp"
#include "lapnav/appliance/result_files.hpp"
#include "lapnav/core/registration/digitisation.hpp"
#include "lapnav/core/registration/marker_detection.hpp"
#include "lapnav/core/registration/point_registration.hpp"
#include "lapnav/io/fiducial_file.hpp"
#include "lapnav/io/volume_file.hpp"

namespace lapnav::app {
namespace {

struct RegisterOptions {
  std::string ct, tracker, targets, out;
  std::string pointer_stream, pointer, tool, save_digitised;  // digitising instead of --tracker-fiducials
  double fle_mm = 0;                                          // 0: estimate from FRE
  core::registration::StillWindowOptions still;
  std::string detect_ct, series, save_detected;  // --detect-ct: find the markers in a CT instead
  core::registration::MarkerDetectionOptions markers;
};

constexpr std::string_view kCommand = "register";

void print_report(const core::registration::PointRegistration& r) {
  const core::Pose& t = r.T_field_ct;
  std::printf("T_field_ct: translation %.2f %.2f %.2f mm, rotation (w x y z) %.6f %.6f %.6f %.6f\n",
              t.translation_mm.x(), t.translation_mm.y(), t.translation_mm.z(), t.rotation.w(), t.rotation.x(),
              t.rotation.y(), t.rotation.z());
  std::printf("FRE %.2f mm RMS over %zu fiducials: how far the registered CT fiducials lie from the digitised ones\n",
              r.fre_rms_mm, r.names.size());
  std::printf("  %-12s %10s %14s\n", "fiducial", "residual", "left out");
  for (std::size_t i = 0; i < r.names.size(); ++i) {
    std::printf("  %-12s %7.2f mm", r.names[i].c_str(), r.residual_mm[i]);
    if (i < r.leave_one_out_mm.size()) std::printf(" %11.2f mm", r.leave_one_out_mm[i]);
    std::printf("\n");
  }
  std::printf("(left out: the fiducial's distance from where the others' registration puts it, a measured TRE)\n");
  std::printf("FLE %.2f mm RMS (%s)\n", r.fle_rms_mm,
              r.fle_estimated ? "estimated from FRE: FRE sqrt(N / (N - 2))" : "given");
  if (!r.targets.empty()) std::printf("predicted TRE (Fitzpatrick, West and Maurer 1998), RMS:\n");
  for (const auto& p : r.targets)
    std::printf("  %-12s %6.2f mm%s\n", p.name.c_str(), p.predicted_tre_mm,
                p.outside ? "  (beyond the fiducials' span)" : "");
  if (r.warnings.empty()) std::printf("no warnings\n");
  for (const auto& w : r.warnings) std::printf("warning: %s\n", w.c_str());
}

// The tip offset `lapnav calibrate pivot` wrote (tip_mm: [x, y, z], in the pointer's frame).
core::Result<Eigen::Vector3d> read_tip(const std::string& path) {
  try {
    const YAML::Node tip = YAML::LoadFile(path)["tip_mm"];
    if (!tip || !tip.IsSequence() || tip.size() != 3)
      return core::invalid(path, "expected tip_mm: [x, y, z], as lapnav calibrate pivot writes it");
    const Eigen::Vector3d v(tip[0].as<double>(), tip[1].as<double>(), tip[2].as<double>());
    if (!v.allFinite()) return core::invalid(path, "tip_mm is not finite");
    return v;
  } catch (const YAML::Exception& e) {
    return core::invalid(path, std::string("not a pointer file (") + e.msg + ")");
  }
}

// The field's fiducials digitised from the pointer's still windows, named after the CT's in order.
core::Result<std::vector<core::registration::Fiducial>> digitise(const RegisterOptions& o,
                                                                 const std::vector<core::registration::Fiducial>& ct) {
  auto tip = read_tip(o.pointer);
  if (!tip) return tip.error();
  auto stream = read_tool_poses(o.pointer_stream, o.tool);
  if (!stream) return stream.error();
  const auto points = core::registration::still_points(stream.value().poses, tip.value(), o.still);
  std::printf("pointer %s: %zu still windows (%.1f s or more within %.2f mm RMS)\n", stream.value().tool.c_str(),
              points.size(), o.still.window_s, o.still.still_rms_mm);
  const std::int64_t t0 = stream.value().poses.empty() ? 0 : stream.value().poses.front().t_ns;
  for (std::size_t i = 0; i < points.size(); ++i)
    std::printf("  %-12s %9.2f %9.2f %9.2f mm, spread %.2f mm over %zu samples, %.1f-%.1f s\n",
                i < ct.size() ? ct[i].name.c_str() : "(extra)", points[i].tip_mm.x(), points[i].tip_mm.y(),
                points[i].tip_mm.z(), points[i].spread_rms_mm, points[i].samples,
                static_cast<double>(points[i].t_first_ns - t0) * 1e-9,
                static_cast<double>(points[i].t_last_ns - t0) * 1e-9);
  if (points.size() != ct.size())
    return core::invalid(o.pointer_stream + ": " + std::to_string(points.size()) + " still windows, but the CT lists " +
                         std::to_string(ct.size()) + " fiducials; hold the pointer still on each, in the list's order");
  std::vector<core::registration::Fiducial> field;
  for (std::size_t i = 0; i < points.size(); ++i) field.push_back({ct[i].name, points[i].tip_mm});
  return field;
}

// The skin markers in a CT, every candidate reported with its verdict; the accepted ones,
// named F1, F2, ... in scan order, become the CT fiducial list (--save-detected).
int run_detect(const RegisterOptions& o) {
  if (!std::isfinite(o.markers.threshold)) return fail(kCommand, "--threshold must be a finite value (HU for CT)");
  if (auto why = o.save_detected.empty() ? std::nullopt : unwritable(o.save_detected)) return fail(kCommand, *why);
  auto file = io::read_volume(o.detect_ct, {o.series});
  if (!file) return fail(kCommand, file.error().message);
  const core::Volume& ct = file.value().volume;
  const auto& m = o.markers;
  std::printf("%s: %s, %zu x %zu x %zu voxels\n", o.detect_ct.c_str(), file.value().format.c_str(), ct.geometry.size[0],
              ct.geometry.size[1], ct.geometry.size[2]);
  if (ct.units != "HU")
    std::printf("warning: the values are not in HU (%s): the threshold applies to them as they are\n",
                ct.units.empty() ? "no units given" : ct.units.c_str());
  std::printf("markers: above %g, %.1f mm across (within %.0f %%), at most %.1f times longer than wide\n", m.threshold,
              m.diameter_mm, m.size_tolerance * 100, m.max_elongation);
  const auto found = core::registration::detect_markers(ct, m);
  std::printf("  %-5s %9s %9s %9s %9s %6s %8s %7s  %s\n", "name", "x_mm", "y_mm", "z_mm", "diam_mm", "elong", "peak",
              "voxels", "verdict");
  std::vector<core::registration::Fiducial> accepted;
  for (const auto& c : found.candidates) {
    std::string name = "-";
    if (c.accepted) {
      name = "F" + std::to_string(accepted.size() + 1);
      accepted.push_back({name, c.centre_mm});
    }
    std::printf("  %-5s %9.2f %9.2f %9.2f %9.2f %6.2f %8g %7zu  %s\n", name.c_str(), c.centre_mm.x(), c.centre_mm.y(),
                c.centre_mm.z(), c.diameter_mm, c.elongation, c.peak, c.voxels, c.verdict.c_str());
  }
  std::printf("%zu markers among %zu candidates; %zu specks too small to be one were not listed\n", accepted.size(),
              found.candidates.size(), found.specks);
  if (accepted.size() < 3) std::printf("warning: a registration needs at least 3 fiducials (4 or more recommended)\n");
  if (!o.save_detected.empty()) {
    if (accepted.empty()) return fail(kCommand, "no marker found: " + o.save_detected + " not written");
    if (auto s = io::write_fiducials(o.save_detected, accepted); !s) return fail(kCommand, s.error().message);
    std::printf("wrote %s\n", o.save_detected.c_str());
  }
  return 0;
}

int run_register(const RegisterOptions& o) {
  if (!o.detect_ct.empty()) {
    if (!o.ct.empty() || !o.tracker.empty() || !o.pointer_stream.empty() || !o.out.empty())
      return fail(
          kCommand,
          "--detect-ct finds markers in a CT; it does not register (leave out --ct-fiducials, --tracker-fiducials, "
          "--pointer-stream and --out)");
    return run_detect(o);
  }
  if (!o.series.empty() || !o.save_detected.empty())
    return fail(kCommand, "--series and --save-detected go with --detect-ct");
  if (o.ct.empty() || o.out.empty())
    return fail(kCommand, "give --ct-fiducials and --out (or --detect-ct CT to find the markers)");
  if (o.tracker.empty() == o.pointer_stream.empty())
    return fail(kCommand, "give --tracker-fiducials, or --pointer-stream and --pointer");
  if (!o.pointer_stream.empty() && o.pointer.empty())
    return fail(kCommand, "--pointer-stream needs --pointer (the pivot calibration's file)");
  if (!o.save_digitised.empty() && o.pointer_stream.empty())
    return fail(kCommand, "--save-digitised goes with --pointer-stream");
  for (const auto* out : {&o.out, &o.save_digitised})
    if (auto why = out->empty() ? std::nullopt : unwritable(*out)) return fail(kCommand, *why);
  auto ct = io::read_fiducials(o.ct);
  if (!ct) return fail(kCommand, ct.error().message);
  auto tracker = o.tracker.empty() ? digitise(o, ct.value()) : io::read_fiducials(o.tracker);
  if (!tracker) return fail(kCommand, tracker.error().message);
  if (!o.save_digitised.empty()) {
    if (auto s = io::write_fiducials(o.save_digitised, tracker.value()); !s) return fail(kCommand, s.error().message);
    std::printf("wrote %s\n", o.save_digitised.c_str());
  }
  std::vector<core::registration::Fiducial> targets;
  if (!o.targets.empty()) {
    auto t = io::read_fiducials(o.targets);
    if (!t) return fail(kCommand, t.error().message);
    targets = std::move(t.value());
  }
  core::registration::RegistrationOptions options;
  if (o.fle_mm > 0) options.fle_rms_mm = o.fle_mm;
  auto r = core::registration::register_fiducials(ct.value(), tracker.value(), targets, options);
  if (!r) return fail(kCommand, r.error().message);
  print_report(r.value());
  const auto& g = r.value();
  YAML::Emitter y;
  y << YAML::BeginMap;
  emit_pose(y, "T_field_ct", g.T_field_ct);
  y << YAML::Key << "fre_rms_mm" << YAML::Value << g.fre_rms_mm;
  y << YAML::Key << "fle_rms_mm" << YAML::Value << g.fle_rms_mm << YAML::Key << "fle_estimated" << YAML::Value
    << g.fle_estimated;
  y << YAML::Key << "fiducials" << YAML::Value << YAML::BeginSeq;
  for (std::size_t i = 0; i < g.names.size(); ++i) {
    y << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << g.names[i] << YAML::Key << "residual_mm"
      << YAML::Value << g.residual_mm[i];
    if (i < g.leave_one_out_mm.size()) y << YAML::Key << "leave_one_out_mm" << YAML::Value << g.leave_one_out_mm[i];
    y << YAML::EndMap;
  }
  y << YAML::EndSeq << YAML::Key << "targets" << YAML::Value << YAML::BeginSeq;
  for (const auto& p : g.targets) {
    y << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << p.name;
    emit_vector(y, "ct_mm", p.ct_mm);
    emit_vector(y, "field_mm", p.field_mm);
    y << YAML::Key << "predicted_tre_mm" << YAML::Value << p.predicted_tre_mm << YAML::Key << "outside_span"
      << YAML::Value << p.outside << YAML::EndMap;
  }
  y << YAML::EndSeq << YAML::Key << "warnings" << YAML::Value << YAML::BeginSeq;
  for (const auto& w : g.warnings) y << w;
  y << YAML::EndSeq << YAML::Key << "registered_at" << YAML::Value << utc_now() << YAML::EndMap;
  if (auto why = write_result(o.out, y)) return fail(kCommand, *why);
  return 0;
}

}  // namespace

Command add_register_command(CLI::App& app) {
  auto o = std::make_shared<RegisterOptions>();
  CLI::App* cmd = app.add_subcommand("register", "register the CT to the tracker's field from paired fiducials");
  cmd->add_option("--ct-fiducials", o->ct, "the fiducials in the CT (CSV: name,x_mm,y_mm,z_mm, LPS)");
  cmd->add_option("--tracker-fiducials", o->tracker, "the same fiducials digitised in the field (CSV)");
  cmd->add_option("--pointer-stream", o->pointer_stream,
                  "instead: the pointer's poses (`lapnav track` CSV), held still on each fiducial in turn");
  cmd->add_option("--pointer", o->pointer,
                  "--pointer-stream: the pointer's tip offset (`lapnav calibrate pivot` YAML)");
  cmd->add_option("--tool", o->tool, "--pointer-stream: the pointer's tool when the stream holds several");
  cmd->add_option("--still-s", o->still.window_s, "--pointer-stream: how long a hold must last")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--still-mm", o->still.still_rms_mm, "--pointer-stream: how still, RMS tip spread")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--save-digitised", o->save_digitised, "--pointer-stream: write the digitised fiducials here (CSV)");
  cmd->add_option("--targets", o->targets, "points in the CT to predict the error at (CSV)");
  cmd->add_option("--fle-mm", o->fle_mm, "the fiducial localisation error, RMS (estimated from FRE if not given)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--out", o->out, "the registration file to write (YAML)");
  cmd->add_option("--detect-ct", o->detect_ct,
                  "instead: list the skin-marker candidates in this CT (a volume lapnav reads)");
  cmd->add_option("--series", o->series, "--detect-ct: the DICOM series UID, when the folder holds several");
  cmd->add_option("--marker-mm", o->markers.diameter_mm, "--detect-ct: the markers' diameter")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--threshold", o->markers.threshold, "--detect-ct: the markers lie above this value (HU for CT)");
  cmd->add_option("--save-detected", o->save_detected,
                  "--detect-ct: write the markers found as the CT fiducial list (CSV)");
  return [o] { return run_register(*o); };
}

}  // namespace lapnav::app
