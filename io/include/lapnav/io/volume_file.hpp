#pragma once
// Volumes from and to files, with their geometry in LPS:
//   a folder, or one file of it     a DICOM series (GDCM; see dicom_series.hpp)
//   .nrrd, .nhdr                    NRRD, attached or detached (NrrdIO, as ITK builds it)
//   .nii, .nii.gz                   NIfTI-1 (nifticlib)
//   .mhd, .mha                      MetaImage (MetaIO, as ITK builds it)
// Every reader ends in the same checks: a usable geometry (VolumeGeometry::invalid) and no
// non-finite voxel. Failures are one sentence naming the file and what was wrong. The read
// runs in a child process (src/isolated_read.hpp), so call it before starting threads.
#include <string>
#include <vector>

#include "lapnav/core/result.hpp"
#include "lapnav/core/volume/volume.hpp"

namespace lapnav::io {

struct VolumeReadOptions {
  std::string series_uid;  // DICOM: the series to read when a folder holds several
  bool in_child = true;    // false: in this process, where a library's fault is the caller's (fuzzing)
  // In a child, the read is given up after this long: a corrupt length field makes GDCM
  // allocate and zero up to 4 GiB (seconds), and a library that loops must not hang the unit.
  double time_limit_s = 120;
};

struct VolumeFile {
  core::Volume volume;
  std::string format;                 // "DICOM", "NRRD", "NIfTI", "MetaImage"
  std::string description;            // DICOM: modality, series description and UID; else empty
  std::vector<std::string> warnings;  // read, but with something the reader had to assume
};

core::Result<VolumeFile> read_volume(const std::string& path, const VolumeReadOptions& options = {});

// NRRD (attached), NIfTI or MetaImage, chosen by the extension as above.
core::Status write_volume(const std::string& path, const core::Volume& volume);

}  // namespace lapnav::io
