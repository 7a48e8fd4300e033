// lapnav volume: what lapnav reads from a CT or label map: its geometry (LPS), value
// range and, for label maps, each label's voxels and physical volume; and conversion between
// the formats it reads and writes.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "commands.hpp"
#include "lapnav/appliance/label_table.hpp"
#include "lapnav/io/volume_file.hpp"

namespace lapnav::app {
namespace {

struct VolumeOptions {
  std::string path, labels, series, out;
  bool json = false;
};

constexpr std::string_view kCommand = "volume";

// The label table beside a volume: scan.nrrd -> scan.labels.yaml (scan.nii.gz -> scan.labels.yaml).
std::string sidecar_labels(const std::string& path) {
  std::filesystem::path p(path);
  if (p.extension() == ".gz") p = p.stem();
  p.replace_extension(".labels.yaml");
  return p.string();
}

struct LabelRow {
  core::LabelCount count;
  const core::Label* label;  // null: a value the table does not list
};

nlohmann::json to_json(const io::VolumeFile& f, const std::pair<double, double>& range,
                       const std::vector<LabelRow>* labels) {
  const core::VolumeGeometry& g = f.volume.geometry;
  nlohmann::json j;
  j["format"] = f.format;
  j["description"] = f.description;
  j["dims"] = {g.size[0], g.size[1], g.size[2]};
  j["spacing_mm"] = {g.spacing_mm.x(), g.spacing_mm.y(), g.spacing_mm.z()};
  j["origin_mm"] = {g.origin_mm.x(), g.origin_mm.y(), g.origin_mm.z()};
  j["direction"] = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) j["direction"].push_back({g.direction(r, 0), g.direction(r, 1), g.direction(r, 2)});
  j["voxel_type"] = std::string(core::voxel_type_name(f.volume.type));
  j["units"] = f.volume.units;
  j["min"] = range.first;
  j["max"] = range.second;
  if (labels) {
    j["labels"] = nlohmann::json::array();
    for (const LabelRow& row : *labels) {
      nlohmann::json l{{"value", row.count.value},
                       {"voxels", row.count.voxels},
                       {"volume_ml", static_cast<double>(row.count.voxels) * g.voxel_volume_ml()}};
      if (row.label) {
        l["name"] = row.label->name;
        l["colour"] = row.label->colour;
        l["opacity"] = row.label->opacity;
      } else {
        l["name"] = nullptr;
      }
      j["labels"].push_back(l);
    }
  }
  j["warnings"] = f.warnings;
  return j;
}

void print_text(const VolumeOptions& o, const io::VolumeFile& f, const std::pair<double, double>& range,
                const std::vector<LabelRow>* labels) {
  const core::VolumeGeometry& g = f.volume.geometry;
  std::printf("%s: %s%s%s\n", o.path.c_str(), f.format.c_str(), f.description.empty() ? "" : ", ",
              f.description.c_str());
  std::printf("dimensions %zu x %zu x %zu voxels of %s\n", g.size[0], g.size[1], g.size[2],
              std::string(core::voxel_type_name(f.volume.type)).c_str());
  std::printf("spacing    %.6g %.6g %.6g mm\n", g.spacing_mm.x(), g.spacing_mm.y(), g.spacing_mm.z());
  std::printf("origin     %.5f %.5f %.5f mm (the centre of voxel 0 0 0, LPS)\n", g.origin_mm.x(), g.origin_mm.y(),
              g.origin_mm.z());
  std::printf("direction  (columns: the index axes i j k in LPS)\n");
  for (int r = 0; r < 3; ++r)
    std::printf("  %9.6f %9.6f %9.6f\n", g.direction(r, 0) + 0.0, g.direction(r, 1) + 0.0,
                g.direction(r, 2) + 0.0);  // + 0.0: no "-0"
  const Eigen::Vector3d extent = g.spacing_mm.cwiseProduct(
      Eigen::Vector3d(static_cast<double>(g.size[0]), static_cast<double>(g.size[1]), static_cast<double>(g.size[2])));
  std::printf("extent     %.1f x %.1f x %.1f mm\n", extent.x(), extent.y(), extent.z());
  std::printf("values     %g to %g%s%s\n", range.first, range.second, f.volume.units.empty() ? "" : " ",
              f.volume.units.c_str());
  if (labels) {
    std::printf("labels     %zu present\n", labels->size());
    for (const LabelRow& row : *labels)
      std::printf("  %5u %-20s %10zu voxels %10.2f ml\n", row.count.value,
                  row.label ? row.label->name.c_str() : "(not in the table)", row.count.voxels,
                  static_cast<double>(row.count.voxels) * g.voxel_volume_ml());
  }
  for (const auto& w : f.warnings) std::printf("warning: %s\n", w.c_str());
}

int run_info(const VolumeOptions& o) {
  auto file = io::read_volume(o.path, {o.series});
  if (!file) return fail(kCommand, file.error().message);
  io::VolumeFile& f = file.value();
  std::string table_path = o.labels;
  std::error_code ec;
  if (table_path.empty() && std::filesystem::is_regular_file(sidecar_labels(o.path), ec))
    table_path = sidecar_labels(o.path);
  std::optional<std::vector<LabelRow>> labels;
  core::LabelTable table;
  if (!table_path.empty()) {
    auto t = read_label_table(table_path);
    if (!t) return fail(kCommand, t.error().message);
    table = std::move(t.value());
    auto counts = core::count_labels(f.volume);
    if (!counts) return fail(kCommand, o.path + ": " + counts.error().message);
    labels.emplace();
    for (const auto& c : counts.value()) {
      labels->push_back({c, table.find(c.value)});
      if (!labels->back().label)
        f.warnings.push_back("the value " + std::to_string(c.value) + " (" + std::to_string(c.voxels) +
                             " voxels) is not in " + table_path);
    }
    for (const auto& l : table.labels)
      if (std::none_of(counts.value().begin(), counts.value().end(),
                       [&](const core::LabelCount& c) { return c.value == l.value; }))
        f.warnings.push_back("the label " + std::to_string(l.value) + " (" + l.name + ") of " + table_path +
                             " has no voxel");
  }
  const auto range = f.volume.range();
  if (o.json)
    std::printf("%s\n", to_json(f, range, labels ? &*labels : nullptr).dump(2).c_str());
  else
    print_text(o, f, range, labels ? &*labels : nullptr);
  return 0;
}

int run_convert(const VolumeOptions& o) {
  auto file = io::read_volume(o.path, {o.series});
  if (!file) return fail(kCommand, file.error().message);
  for (const auto& w : file.value().warnings) std::printf("warning: %s\n", w.c_str());
  if (auto s = io::write_volume(o.out, file.value().volume); !s) return fail(kCommand, s.error().message);
  const auto& g = file.value().volume.geometry;
  std::printf("wrote %s: %zu x %zu x %zu voxels of %s\n", o.out.c_str(), g.size[0], g.size[1], g.size[2],
              std::string(core::voxel_type_name(file.value().volume.type)).c_str());
  return 0;
}

}  // namespace

Command add_volume_command(CLI::App& app) {
  auto o = std::make_shared<VolumeOptions>();
  CLI::App* cmd =
      app.add_subcommand("volume", "read CT volumes and label maps: geometry, values, labels; convert formats");
  cmd->require_subcommand(1);
  CLI::App* info = cmd->add_subcommand("info", "dimensions, spacing, origin, direction (LPS), value range and labels");
  info->add_option("path", o->path, "a DICOM folder or file, .nrrd/.nhdr, .nii/.nii.gz or .mhd/.mha")->required();
  info->add_option("--labels", o->labels,
                   "the label table (YAML) when PATH is a label map; default: PATH's .labels.yaml if present");
  info->add_option("--series", o->series, "DICOM: the Series Instance UID, when the folder holds several");
  info->add_flag("--json", o->json, "print JSON (keys dims, spacing_mm, origin_mm, direction, min, max, labels)");
  CLI::App* convert = cmd->add_subcommand("convert", "write a volume as NRRD, NIfTI or MetaImage, with its geometry");
  convert->add_option("path", o->path, "the volume to read (as for info)")->required();
  convert->add_option("out", o->out, "the file to write: .nrrd, .nhdr, .nii, .nii.gz, .mhd or .mha")->required();
  convert->add_option("--series", o->series, "DICOM: the Series Instance UID, when the folder holds several");
  return [o, info] { return info->parsed() ? run_info(*o) : run_convert(*o); };
}

}  // namespace lapnav::app
