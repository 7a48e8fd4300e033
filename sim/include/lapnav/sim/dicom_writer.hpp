#pragma once
// Synthetic patient data as a scanner writes it: a CT volume written as a DICOM
// series, one CT Image Storage file per slice, with Image Position/Orientation (Patient), Pixel
// Spacing and a Rescale Intercept (HU = 12-bit stored value + intercept), so the series reader's sorting, geometry and
// rescaling can be checked against a volume whose truth is known. Voxels are HU, from the intercept to 4095 above it.
#include <string>

#include "lapnav/core/result.hpp"
#include "lapnav/core/volume/volume.hpp"

namespace lapnav::sim {

struct DicomSeriesOptions {
  std::string series_uid = "1.2.826.0.1.3680043.8.498.1";  // a UID under a test root
  std::string description = "lapnav synthetic";
  double intercept = -1024;         // stored = HU - intercept, 12 bits unsigned
  bool reverse_file_order = false;  // name the files against the slice order, as some scanners do
};

// Writes `ct` (int16, HU) to folder/slice_NNN.dcm. The folder must exist.
core::Status write_dicom_series(const std::string& folder, const core::Volume& ct,
                                const DicomSeriesOptions& options = {});

}  // namespace lapnav::sim
