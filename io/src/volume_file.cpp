#include "lapnav/io/volume_file.hpp"

#include <cctype>
#include <cmath>
#include <exception>
#include <filesystem>
#include <new>

#include "isolated_read.hpp"
#include "lapnav/io/dicom_series.hpp"
#include "volume_formats.hpp"

namespace lapnav::io {
namespace {

// "NRRD", "NIfTI", "MetaImage" from the file name, or empty.
std::string format_of(const std::string& path) {
  std::string lower = path;
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* suffix : {".nrrd", ".nhdr"})
    if (lower.ends_with(suffix)) return "NRRD";
  for (const char* suffix : {".nii", ".nii.gz"})
    if (lower.ends_with(suffix)) return "NIfTI";
  for (const char* suffix : {".mhd", ".mha"})
    if (lower.ends_with(suffix)) return "MetaImage";
  return "";
}

// The checks every reader ends in: a geometry the overlay can use, and finite voxels.
core::Status check(const std::string& path, const core::Volume& v) {
  if (const auto why = v.geometry.invalid()) return core::invalid(path, *why);
  if (v.type == core::VoxelType::float32) {
    const auto voxels = v.voxels<float>();
    for (std::size_t i = 0; i < voxels.size(); ++i)
      if (!std::isfinite(voxels[i])) {
        const std::size_t ni = v.geometry.size[0], nj = v.geometry.size[1];
        return core::invalid(path, "voxel (" + std::to_string(i % ni) + ", " + std::to_string(i / ni % nj) + ", " +
                                       std::to_string(i / (ni * nj)) + ") is " +
                                       (std::isnan(voxels[i]) ? "not a number" : "infinite"));
      }
  }
  return {};
}

}  // namespace

core::Result<VolumeFile> read_volume(const std::string& path, const VolumeReadOptions& options) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return core::invalid(path, "does not exist");
  const std::string format = format_of(path);
  // The libraries allocate what a header claims (GDCM an element's 32-bit length, MetaIO its
  // arrays) and may throw, or abort (isolated_read.hpp): a corrupt file is refused, not a crash.
  const auto read_format = [&]() -> core::Result<VolumeFile> {
    try {
      return format == "NRRD"        ? detail::read_nrrd(path)
             : format == "NIfTI"     ? detail::read_nifti(path)
             : format == "MetaImage" ? detail::read_metaimage(path)
                                     : read_dicom_series(path, options);
    } catch (const std::bad_alloc&) {
      return core::invalid(path, "claims more memory than there is (a corrupt header)");
    } catch (const std::exception& e) {
      return core::invalid(path, std::string("cannot be read: ") + e.what());
    }
  };
  core::Result<VolumeFile> read =
      options.in_child ? detail::read_in_child(path, read_format, options.time_limit_s) : read_format();
  if (!read) {
    if (format.empty() && !std::filesystem::is_directory(path, ec) &&
        read.error().message == path + ": is not a DICOM file")
      return core::invalid(
          path, "is not a volume lapnav reads (a DICOM folder or file, .nrrd, .nhdr, .nii, .nii.gz, .mhd, .mha)");
    return read;
  }
  if (const core::Status s = check(path, read.value().volume); !s) return s.error();
  return read;
}

core::Status write_volume(const std::string& path, const core::Volume& volume) {
  const std::string format = format_of(path);
  if (format.empty())
    return core::invalid(path, "names no volume format lapnav writes (.nrrd, .nhdr, .nii, .nii.gz, .mhd, .mha)");
  if (const auto why = volume.geometry.invalid()) return core::invalid(path, "cannot be written: " + *why);
  return format == "NRRD"    ? detail::write_nrrd(path, volume)
         : format == "NIfTI" ? detail::write_nifti(path, volume)
                             : detail::write_metaimage(path, volume);
}

}  // namespace lapnav::io
