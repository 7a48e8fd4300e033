#pragma once
// Surface meshes of label-map structures (the label layer): the boundary of one label
// value as a closed triangle mesh in CT millimetres (LPS), smoothed and decimated to a budget.
//
// Extraction is naive surface nets (Gibson 1998, "Constrained elastic surface nets"), written here
// rather than taken from VTK: a label map is binary per structure, for which marching cubes'
// 256-case table buys nothing over surface nets' one rule, and Debian's VTK would bring hundreds of
// megabytes for one filter. The samples are the voxel centres; every cell (the cube between eight
// neighbouring centres) that the boundary crosses gets one vertex, and every edge between an inside
// and an outside centre one quad joining the four cells around it, turned so that its front faces
// outwards. The mesh is closed by construction: each mesh edge is shared by an even number of faces
// (two, except where a cell face is a checkerboard of inside and outside, which a voxelised smooth
// organ almost never has).
//
// Smoothing is Taubin's (it does not shrink the surface as plain Laplacian smoothing does), in
// millimetres, with each vertex kept inside its own cell (the "constrained" of the title): the
// surface never leaves the band of voxels where the label's boundary lies, so it is within one
// voxel of the segmentation by construction, and the staircase of the voxels is gone.
//
// Decimation is meshoptimizer's quadric edge collapse (Debian's libmeshoptimizer), down to the
// triangle budget.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "lapnav/core/result.hpp"
#include "lapnav/core/volume/volume.hpp"

namespace lapnav::core {

struct TriangleMesh {
  std::vector<Eigen::Vector3f> positions_mm;  // LPS
  std::vector<Eigen::Vector3f> normals;       // unit, outwards (area-weighted face normals)
  std::vector<std::uint32_t> indices;         // three per triangle, counter-clockwise seen from outside
  std::size_t triangle_count() const { return indices.size() / 3; }
};

struct LabelSurfaceOptions {
  int smoothing_iterations = 32;    // Taubin pairs; tests/unit/test_label_surface.cpp shows the trade
  std::size_t triangle_budget = 0;  // 0: as extracted
};

struct LabelSurface {
  TriangleMesh mesh;
  std::size_t extracted_triangles = 0;  // before decimation
  double decimation_error_mm = 0;       // meshoptimizer's estimate of the largest deviation it caused
};

// The surface of the voxels whose value is `value`. Refused: a volume that is not a label map (see
// count_labels), a value no voxel has.
Result<LabelSurface> label_surface(const Volume& labels, std::uint16_t value, const LabelSurfaceOptions& options = {});

}  // namespace lapnav::core
