#pragma once
// Skin-marker fiducials in a CT: bright, compact blobs of a known size. Voxels above
// a threshold are grouped into 26-connected components; each component is a candidate, judged by
//   size       the diameter of the sphere with the component's volume, against the marker's;
//   compactness sqrt(largest / smallest eigenvalue) of the component's spatial covariance, each
//              voxel counted as the uniform box it is (variance spacing^2/12 per axis), so a
//              marker that spans only one thick slice still reads as round.
// Bone and contrast-filled vessels are far larger than a marker and fail on size; noise specks
// are far smaller and are only counted. An accepted marker is placed at the first moment of its
// contrast above the surrounding tissue (sub-voxel; see centroid() in the .cpp), a rejected
// candidate at the mean of its voxels.
#include <string>
#include <vector>

#include "lapnav/core/volume/volume.hpp"

namespace lapnav::core::registration {

struct MarkerDetectionOptions {
  double threshold = 1500;        // the marker's material lies above (HU for CT)
  double diameter_mm = 4;         // the marker's nominal diameter
  double size_tolerance = 0.5;    // accepted: equivalent diameter within this fraction of it
  double max_elongation = 2;      // accepted: at most this ratio of principal extents
  double speck_fraction = 0.125;  // components under this fraction of the marker's volume are specks
};

struct MarkerCandidate {
  Eigen::Vector3d centre_mm = Eigen::Vector3d::Zero();  // LPS
  std::size_t voxels = 0;
  double volume_mm3 = 0;
  double diameter_mm = 0;  // of the sphere with that volume
  double elongation = 0;
  double peak = 0;  // the brightest voxel
  bool accepted = false;
  std::string verdict;  // why it was rejected, or "marker"
};

struct MarkerDetection {
  std::vector<MarkerCandidate> candidates;  // every component larger than a speck, in scan order
  std::size_t specks = 0;                   // components smaller than that, not listed
};

MarkerDetection detect_markers(const Volume& ct, const MarkerDetectionOptions& options = {});

}  // namespace lapnav::core::registration
