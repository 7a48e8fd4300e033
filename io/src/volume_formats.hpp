#pragma once
// The readers and writers behind volume_file.hpp, one file per format, each on its format's
// own library: NrrdIO (NRRD), nifticlib (NIfTI-1), MetaIO (MetaImage). Each refuses sizes a
// header claims beyond VolumeGeometry::max_voxels before allocating them.
#include "lapnav/io/volume_file.hpp"

namespace lapnav::io::detail {

core::Result<VolumeFile> read_nrrd(const std::string& path);
core::Result<VolumeFile> read_nifti(const std::string& path);
core::Result<VolumeFile> read_metaimage(const std::string& path);

core::Status write_nrrd(const std::string& path, const core::Volume& volume);
core::Status write_nifti(const std::string& path, const core::Volume& volume);
core::Status write_metaimage(const std::string& path, const core::Volume& volume);

inline const char* const truncated = "the voxel data ends before the size its header gives (truncated)";

}  // namespace lapnav::io::detail
