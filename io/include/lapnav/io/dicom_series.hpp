#pragma once
// DICOM CT/MR series, read with GDCM. Slices are sorted by their position along the
// slice normal (row cosine x column cosine, PS3.3 C.7.6.2.1.1); the slice spacing comes from
// those positions, not from Slice Thickness; voxels are rescaled to Hounsfield units (PS3.3
// C.11.1.1.2). Refused, with the files named: a folder holding several series unless one is
// chosen (they are listed), missing or duplicated slices, non-uniform spacing, slices whose
// orientation, size or pixel spacing differ, gantry tilt (the thesis' geometry assumes none),
// multi-frame and colour images, unreadable pixel data.
#include "lapnav/io/volume_file.hpp"

namespace lapnav::io {

// `path` is a folder (its files; others that are not DICOM are skipped) or one DICOM file (the
// series it belongs to, from its folder).
core::Result<VolumeFile> read_dicom_series(const std::string& path, const VolumeReadOptions& options);

}  // namespace lapnav::io
