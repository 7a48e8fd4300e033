#pragma once
// The simulated patient: an abdominal CT in the portal venous phase and its
// planning label map, made from shapes whose truth is known, in LPS millimetres.
//   body    an elliptic cylinder of soft tissue (40 HU) under a fat rim (-100 HU), in air;
//           the spine a bone cylinder (700 HU) behind;
//   liver   label 1, 100 HU: an ellipsoid in the patient's right upper abdomen whose left lobe
//           tapers;
//   portal  label 2, 180 HU: a trunk from the hilum and its right and left branches;
//   hepatic label 3, 160 HU: three veins converging behind and above;
//   tumour  label 4, 45 HU (hypodense): a ball in the right lobe.
// Vessels are capsules (segments with a radius), so the distance from any point to the nearest
// vessel wall is known exactly. The CT carries Gaussian noise.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "lapnav/core/volume/labels.hpp"
#include "lapnav/core/volume/volume.hpp"

namespace lapnav::sim {

struct LiverPhantomOptions {
  std::array<std::size_t, 3> size{512, 512, 90};
  Eigen::Vector3d spacing_mm{0.7, 0.7, 2.5};
  double noise_hu = 8;
  unsigned seed = 1;
  // The same extent on a 2 x 2 x 2.5 mm grid: 180 x 180 x 90 voxels, quick enough for tests.
  static LiverPhantomOptions coarse() {
    LiverPhantomOptions o;
    o.size = {180, 180, 90};
    o.spacing_mm = {2, 2, 2.5};
    return o;
  }
};

struct Capsule {
  Eigen::Vector3d a_mm, b_mm;
  double radius_mm = 0;
  std::uint16_t label = 0;
  double distance_mm(const Eigen::Vector3d& p) const;  // to the wall; negative inside
};

struct LiverPhantom {
  core::Volume ct;      // int16, HU
  core::Volume labels;  // uint8
  core::LabelTable table;
  // The truth the volumes were made from.
  Eigen::Vector3d liver_centre_mm;
  std::vector<Capsule> vessels;
  Eigen::Vector3d tumour_centre_mm;
  double tumour_radius_mm = 0;
};

enum PhantomLabel : std::uint16_t { liver = 1, portal_vein = 2, hepatic_vein = 3, tumour = 4 };

// The shapes are placed about the volume's centre; the default extent (358 x 358 x 225 mm) holds
// them all, a smaller one cuts them off. Coarser grids over the same extent suit tests.
LiverPhantom make_liver_phantom(const LiverPhantomOptions& options = {});

}  // namespace lapnav::sim
