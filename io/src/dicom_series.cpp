#include "lapnav/io/dicom_series.hpp"

#include <gdcmImageReader.h>
#include <gdcmScanner.h>
#include <gdcmTrace.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <numbers>
#include <sstream>
#include <type_traits>

#include "lapnav/core/sentence.hpp"

namespace lapnav::io {
namespace {

namespace fs = std::filesystem;
using core::sentence;

const gdcm::Tag series_uid_tag(0x0020, 0x000e), position_tag(0x0020, 0x0032), orientation_tag(0x0020, 0x0037),
    pixel_spacing_tag(0x0028, 0x0030), rows_tag(0x0028, 0x0010), columns_tag(0x0028, 0x0011), slope_tag(0x0028, 0x1053),
    intercept_tag(0x0028, 0x1052), rescale_type_tag(0x0028, 0x1054), modality_tag(0x0008, 0x0060),
    description_tag(0x0008, 0x103e), thickness_tag(0x0018, 0x0050), tilt_tag(0x0018, 0x1120),
    frames_tag(0x0028, 0x0008);

std::string trimmed(const char* s) {
  std::string t = s ? s : "";
  while (!t.empty() && (t.back() == ' ' || t.back() == '\0')) t.pop_back();
  while (!t.empty() && t.front() == ' ') t.erase(t.begin());
  return t;
}

// A DICOM multi-valued decimal string ("a\b\c"); empty when absent or unparsable.
std::vector<double> numbers(const char* s) {
  std::vector<double> v;
  std::stringstream in(trimmed(s));
  std::string item;
  while (std::getline(in, item, '\\')) {
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (end == item.c_str() || !std::isfinite(x)) return {};
    v.push_back(x);
  }
  return v;
}

struct Slice {
  std::string file;  // its name in the folder
  fs::path path;
  Eigen::Vector3d position;
  double along_normal = 0;
  double slope = 1, intercept = 0;
};

struct SeriesGeometry {
  Eigen::Vector3d row, column, normal;  // row: along increasing column index (i), column: along rows (j)
  double spacing_i = 0, spacing_j = 0;
  std::size_t columns = 0, rows = 0;
};

// The output voxel type that holds every rescaled value exactly: the smallest signed integer
// type when slopes and intercepts are integers, else float.
core::VoxelType output_type(const std::vector<Slice>& slices, const gdcm::PixelFormat& format) {
  const int bits = format.GetBitsStored();
  const bool is_signed = format.GetPixelRepresentation() == 1;
  const double lo_raw = is_signed ? -std::ldexp(1.0, bits - 1) : 0,
               hi_raw = std::ldexp(1.0, is_signed ? bits - 1 : bits) - 1;
  double lo = 0, hi = 0;
  bool integral = true;
  for (const Slice& s : slices) {
    integral = integral && s.slope == std::round(s.slope) && s.intercept == std::round(s.intercept);
    const double a = s.slope * lo_raw + s.intercept, b = s.slope * hi_raw + s.intercept;
    lo = std::min({lo, a, b});
    hi = std::max({hi, a, b});
  }
  if (!integral) return core::VoxelType::float32;
  if (lo >= -32768 && hi <= 32767) return core::VoxelType::int16;
  return core::VoxelType::int32;
}

// Stored value `raw` with `bits` significant bits (PS3.5 8.1.1: the bits above are not the value's).
double stored_value(std::uint32_t raw, int bits, bool is_signed) {
  const std::uint32_t mask = bits >= 32 ? 0xffffffffu : (1u << bits) - 1;
  const std::uint32_t v = raw & mask;
  if (is_signed && (v >> (bits - 1)) & 1u) return static_cast<double>(v) - std::ldexp(1.0, bits);
  return static_cast<double>(v);
}

core::Status read_pixels(const Slice& s, std::size_t k, const SeriesGeometry& g, const gdcm::PixelFormat& format,
                         core::Volume& volume) {
  gdcm::ImageReader reader;
  reader.SetFileName(s.path.c_str());
  // GDCM reads pixel data that stops short of its length as if it were whole (zero-filled),
  // and says so only in a warning: that warning is what tells a truncated file.
  std::ostringstream gdcm_warnings;
  gdcm::Trace::SetWarningStream(gdcm_warnings);
  const bool read = reader.Read();
  gdcm::Trace::SetWarningStream(std::cerr);
  if (!read) return core::invalid(s.path.string(), "its pixel data cannot be read (truncated or corrupt)");
  if (gdcm_warnings.str().find("Incomplete Pixel Data") != std::string::npos)
    return core::invalid(s.path.string(), "its pixel data is shorter than its header says (truncated)");
  const gdcm::Image& image = reader.GetImage();
  const gdcm::PixelFormat& pf = image.GetPixelFormat();
  if (pf.GetSamplesPerPixel() != 1 || image.GetPhotometricInterpretation().GetSamplesPerPixel() != 1)
    return core::invalid(s.path.string(), "is a colour image; a CT series is monochrome");
  if (image.GetNumberOfDimensions() != 2 && image.GetDimension(2) != 1)
    return core::invalid(s.path.string(), "holds several frames (multi-frame DICOM is not supported)");
  if (image.GetDimension(0) != g.columns || image.GetDimension(1) != g.rows ||
      pf.GetBitsAllocated() != format.GetBitsAllocated() || pf.GetBitsStored() != format.GetBitsStored() ||
      pf.GetPixelRepresentation() != format.GetPixelRepresentation())
    return core::invalid(s.path.string(), "has a different image size or pixel format from the series' first slice");
  const std::size_t pixels = g.columns * g.rows, bytes = pf.GetBitsAllocated() / 8;
  // Native (uncompressed) pixel data shorter than the image: GDCM 3.0's RAW codec would read
  // past its end (found by fuzzing); compressed data comes as fragments and its codec checks.
  if (const gdcm::ByteValue* native = image.GetDataElement().GetByteValue();
      native && native->GetLength() < pixels * bytes)
    return core::invalid(s.path.string(),
                         "its pixel data is shorter than its rows and columns need (truncated or corrupt)");
  std::vector<char> buffer(image.GetBufferLength());
  if (bytes == 0 || buffer.size() < pixels * bytes || !image.GetBuffer(buffer.data()))
    return core::invalid(s.path.string(), "its pixel data is shorter than its rows and columns need (truncated)");
  const int bits = pf.GetBitsStored();
  const bool is_signed = pf.GetPixelRepresentation() == 1;
  const auto rescale = [&](auto* out) {
    for (std::size_t p = 0; p < pixels; ++p) {
      std::uint32_t raw = 0;
      std::memcpy(&raw, buffer.data() + p * bytes, bytes);  // GDCM delivers native (little-endian) order
      out[p] =
          static_cast<std::remove_pointer_t<decltype(out)>>(s.slope * stored_value(raw, bits, is_signed) + s.intercept);
    }
  };
  switch (volume.type) {
    case core::VoxelType::int16: rescale(volume.voxels<std::int16_t>().data() + pixels * k); break;
    case core::VoxelType::int32: rescale(volume.voxels<std::int32_t>().data() + pixels * k); break;
    default: rescale(volume.voxels<float>().data() + pixels * k); break;
  }
  return {};
}

std::string list_series(const std::map<std::string, std::vector<std::string>>& series, const gdcm::Scanner& scan) {
  std::string text;
  for (const auto& [uid, files] : series) {
    const std::string modality = trimmed(scan.GetValue(files.front().c_str(), modality_tag)),
                      description = trimmed(scan.GetValue(files.front().c_str(), description_tag));
    text.append(text.empty() ? "" : "; ")
        .append(uid)
        .append(" (")
        .append(modality)
        .append(" '")
        .append(description)
        .append("', ");
    text.append(std::to_string(files.size())).append(files.size() == 1 ? " file)" : " files)");
  }
  return text;
}

}  // namespace

core::Result<VolumeFile> read_dicom_series(const std::string& path, const VolumeReadOptions& options) {
  std::error_code ec;
  const bool is_folder = fs::is_directory(path, ec);
  fs::path folder = is_folder ? fs::path(path) : fs::path(path).parent_path();
  if (folder.empty()) folder = ".";
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(folder, ec))
    if (entry.is_regular_file()) files.push_back((folder / entry.path().filename()).string());
  if (ec) return core::invalid(path, "cannot be listed: " + ec.message());
  std::sort(files.begin(), files.end());

  gdcm::Scanner scan;
  for (const gdcm::Tag& t :
       {series_uid_tag, position_tag, orientation_tag, pixel_spacing_tag, rows_tag, columns_tag, slope_tag,
        intercept_tag, rescale_type_tag, modality_tag, description_tag, thickness_tag, tilt_tag, frames_tag})
    scan.AddTag(t);
  // One file is judged alone before its folder is scanned: a file that is not DICOM must not
  // be answered for by its neighbours (GDCM aborts on some files in /etc, for one).
  if (!is_folder) {
    const std::string key = (folder / fs::path(path).filename()).string();
    if (!scan.Scan({key}) || !scan.IsKey(key.c_str())) return core::invalid(path, "is not a DICOM file");
  }
  if (!scan.Scan(files)) return core::invalid(path, "cannot be scanned for DICOM files");
  std::map<std::string, std::vector<std::string>> series;
  for (const std::string& f : files)
    if (scan.IsKey(f.c_str())) series[trimmed(scan.GetValue(f.c_str(), series_uid_tag))].push_back(f);
  if (series.empty() && is_folder) return core::invalid(path, "holds no DICOM file");

  std::string uid = options.series_uid;
  if (!is_folder) {  // one file: the series it belongs to
    const std::string key = (folder / fs::path(path).filename()).string();
    if (uid.empty()) uid = trimmed(scan.GetValue(key.c_str(), series_uid_tag));
  }
  if (uid.empty() && series.size() > 1)
    return core::invalid(path, "holds " + std::to_string(series.size()) +
                                   " series; choose one by its UID: " + list_series(series, scan));
  if (uid.empty()) uid = series.begin()->first;
  if (!series.count(uid))
    return core::invalid(path, "holds no series with UID " + uid + "; it holds " + list_series(series, scan));
  const std::vector<std::string>& names = series[uid];

  // Geometry from the first slice; every other must agree (PS3.3 C.7.6.2: IOP, pixel spacing).
  const auto name_of = [](const std::string& f) { return fs::path(f).filename().string(); };
  SeriesGeometry g;
  std::vector<Slice> slices;
  std::vector<double> first_orientation;
  std::vector<std::string> warnings;
  double first_thickness = 0;
  for (const std::string& f : names) {
    const std::string where = (folder / name_of(f)).string();
    const auto value = [&](const gdcm::Tag& t) { return scan.GetValue(f.c_str(), t); };
    const std::vector<double> position = numbers(value(position_tag)), orientation = numbers(value(orientation_tag)),
                              spacing = numbers(value(pixel_spacing_tag)), rows = numbers(value(rows_tag)),
                              columns = numbers(value(columns_tag)), tilt = numbers(value(tilt_tag)),
                              frames = numbers(value(frames_tag));
    if (position.size() != 3) return core::invalid(where, "has no usable Image Position (Patient) (0020,0032)");
    if (orientation.size() != 6) return core::invalid(where, "has no usable Image Orientation (Patient) (0020,0037)");
    if (spacing.size() != 2 || spacing[0] <= 0 || spacing[1] <= 0)
      return core::invalid(where, "has no usable Pixel Spacing (0028,0030)");
    if (!tilt.empty() && std::abs(tilt[0]) > 1e-3)
      return core::invalid(
          where, sentence("was acquired with the gantry tilted by %.2f degrees (0018,1120); resample the series to "
                          "untilted slices first (the overlay's geometry assumes none)",
                          tilt[0]));
    if (!frames.empty() && frames[0] > 1)
      return core::invalid(where, "holds several frames (multi-frame DICOM is not supported)");
    if (slices.empty()) {
      first_orientation = orientation;
      g.row = Eigen::Vector3d(orientation[0], orientation[1], orientation[2]);
      g.column = Eigen::Vector3d(orientation[3], orientation[4], orientation[5]);
      if (std::abs(g.row.norm() - 1) > 1e-3 || std::abs(g.column.norm() - 1) > 1e-3 ||
          std::abs(g.row.dot(g.column)) > 1e-3)
        return core::invalid(where, "has Image Orientation (Patient) whose row and column cosines are not orthonormal");
      g.row.normalize();
      g.column = (g.column - g.column.dot(g.row) * g.row).normalized();
      g.normal = g.row.cross(g.column);
      g.spacing_i = spacing[1];  // Pixel Spacing is (between rows, between columns)
      g.spacing_j = spacing[0];
      g.rows = rows.empty() ? 0 : static_cast<std::size_t>(rows[0]);
      g.columns = columns.empty() ? 0 : static_cast<std::size_t>(columns[0]);
      const std::vector<double> thickness = numbers(value(thickness_tag));
      first_thickness = thickness.empty() ? 0 : thickness[0];
    } else {
      for (int a = 0; a < 6; ++a)
        if (std::abs(orientation[a] - first_orientation[a]) > 1e-4)
          return core::invalid(
              where, "is oriented differently from " + name_of(names.front()) + " (Image Orientation (Patient))");
      if (std::abs(spacing[1] - g.spacing_i) > 1e-6 || std::abs(spacing[0] - g.spacing_j) > 1e-6)
        return core::invalid(where, "has a different Pixel Spacing from " + name_of(names.front()));
      if (rows.empty() || columns.empty() || rows[0] != static_cast<double>(g.rows) ||
          columns[0] != static_cast<double>(g.columns))
        return core::invalid(where, "has a different number of rows or columns from " + name_of(names.front()));
    }
    Slice s{name_of(f), f, Eigen::Vector3d(position[0], position[1], position[2])};
    s.along_normal = g.normal.dot(s.position);
    const std::vector<double> slope = numbers(value(slope_tag)), intercept = numbers(value(intercept_tag));
    if (!slope.empty()) s.slope = slope[0];
    if (!intercept.empty()) s.intercept = intercept[0];
    if (s.slope == 0) return core::invalid(where, "has a Rescale Slope (0028,1053) of 0");
    slices.push_back(s);
  }
  if (g.rows == 0 || g.columns == 0) return core::invalid(path, "has slices without Rows or Columns");
  std::sort(slices.begin(), slices.end(),
            [](const Slice& a, const Slice& b) { return a.along_normal < b.along_normal; });

  // Spacing from positions: every step equal (within 1 % or 0.02 mm), no two slices at one place.
  double spacing_k = 0;
  if (slices.size() == 1) {
    spacing_k = first_thickness > 0 ? first_thickness : 1;
    warnings.push_back(sentence("one slice only: its spacing is taken from Slice Thickness (%.2f mm)", spacing_k));
  } else {
    std::vector<double> steps;
    for (std::size_t k = 1; k < slices.size(); ++k)
      steps.push_back(slices[k].along_normal - slices[k - 1].along_normal);
    std::vector<double> sorted = steps;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
    spacing_k = sorted[sorted.size() / 2];
    const double tolerance = std::max(0.02, 0.01 * spacing_k);
    for (std::size_t k = 0; k < steps.size(); ++k) {
      const std::string pair = slices[k].file + " and " + slices[k + 1].file;
      if (steps[k] < tolerance)
        return core::invalid(path, sentence("holds two slices at the same position (%.2f mm along the normal): ",
                                            slices[k].along_normal) +
                                       pair + " (a duplicated slice)");
      const double ratio = steps[k] / spacing_k;
      if (std::abs(steps[k] - spacing_k) <= tolerance) continue;
      if (ratio > 1.5 && std::abs(ratio - std::round(ratio)) < 0.1)
        return core::invalid(path,
                             sentence("is missing %.0f slice(s) between ", std::round(ratio) - 1) + pair +
                                 sentence(" (%.2f mm apart, the series' spacing is %.2f mm)", steps[k], spacing_k));
      return core::invalid(path, "has non-uniform slice spacing: " + pair +
                                     sentence(" are %.3f mm apart, the others %.3f mm", steps[k], spacing_k));
    }
    // Positions that step sideways as well as along the normal: a tilted gantry or a sheared stack.
    for (const Slice& s : slices) {
      const Eigen::Vector3d d = s.position - slices.front().position;
      const double sideways = (d - d.dot(g.normal) * g.normal).norm();
      if (sideways > 0.05)
        return core::invalid(
            path,
            sentence("has slices that step sideways (%.2f mm by ", sideways) + s.file +
                sentence(", %.2f degrees off the normal): a tilted gantry or a sheared stack, which the overlay's "
                         "geometry does not support",
                         std::atan2(sideways, std::abs(d.dot(g.normal))) * 180 / std::numbers::pi));
    }
    if (first_thickness > 0 && std::abs(first_thickness - spacing_k) > tolerance)
      warnings.push_back(
          sentence("the slices are %.2f mm apart (from their positions) but %.2f mm thick; the spacing is taken "
                   "from the positions",
                   spacing_k, first_thickness));
  }

  VolumeFile out;
  out.format = "DICOM";
  core::VolumeGeometry& geometry = out.volume.geometry;
  geometry.size = {g.columns, g.rows, slices.size()};
  geometry.spacing_mm = Eigen::Vector3d(g.spacing_i, g.spacing_j, spacing_k);
  geometry.origin_mm = slices.front().position;
  geometry.direction << g.row, g.column, g.normal;

  if (const auto why = geometry.invalid())
    return core::invalid(path, *why);  // before allocating what the headers claim
  gdcm::ImageReader first;
  first.SetFileName(slices.front().path.c_str());
  if (!first.Read())
    return core::invalid(slices.front().path.string(), "its pixel data cannot be read (truncated or corrupt)");
  const gdcm::PixelFormat format = first.GetImage().GetPixelFormat();
  if (format.GetBitsAllocated() != 8 && format.GetBitsAllocated() != 16 && format.GetBitsAllocated() != 32)
    return core::invalid(slices.front().path.string(), "has pixels of an unsupported size");
  out.volume = core::Volume::zeros(geometry, output_type(slices, format));
  for (std::size_t k = 0; k < slices.size(); ++k)
    if (const core::Status s = read_pixels(slices[k], k, g, format, out.volume); !s) return s.error();

  const std::string modality = trimmed(scan.GetValue(names.front().c_str(), modality_tag)),
                    rescale_type = trimmed(scan.GetValue(names.front().c_str(), rescale_type_tag));
  out.volume.units = !rescale_type.empty() ? rescale_type : modality == "CT" ? "HU" : "";
  const std::string description = trimmed(scan.GetValue(names.front().c_str(), description_tag));
  out.description = modality + (description.empty() ? "" : " '" + description + "'") + " series " + uid;
  out.warnings = warnings;
  return out;
}

}  // namespace lapnav::io
