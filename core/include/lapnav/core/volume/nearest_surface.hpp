#pragma once
// How far a tracked instrument's tip is from a structure (tools): the nearest point of
// the structure's surface mesh (label_surface.hpp), the surface the overlay draws, so that the
// number on the HUD and the picture agree. Every triangle is visited (Ericson, "Real-Time
// Collision Detection", 5.1.5, the closest point on a triangle by its Voronoi regions): a
// structure's mesh of 10^4 to 10^5 triangles takes well under a millisecond to a few (see
// bench_liver_scene), which a frame can spend; a tree would be the next step if it cannot.
#include <Eigen/Core>
#include <cstddef>
#include <optional>

#include "lapnav/core/volume/label_surface.hpp"

namespace lapnav::core {

struct SurfacePoint {
  Eigen::Vector3d point_mm;  // on the surface
  double distance_mm = 0;    // from the query point
  std::size_t triangle = 0;
};

// The closest point of triangle (a, b, c) to p.
Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                          const Eigen::Vector3d& c);

// The mesh's closest point to p; none for a mesh without triangles.
std::optional<SurfacePoint> nearest_surface_point(const TriangleMesh& mesh, const Eigen::Vector3d& p);

}  // namespace lapnav::core
