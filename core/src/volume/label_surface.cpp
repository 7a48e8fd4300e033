#include "lapnav/core/volume/label_surface.hpp"

#include <meshoptimizer.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <string>

#include "lapnav/core/volume/labels.hpp"

namespace lapnav::core {
namespace {

using Index3 = std::array<long, 3>;

// The label's voxels as a mask over its bounding box grown by one voxel, so that every cell the
// boundary crosses, the outermost included, lies in the grid. Cell c spans centres c and c + 1.
class Mask {
 public:
  Mask(const Volume& labels, std::uint16_t value) : size_(labels.geometry.size) {
    const VolumeGeometry& g = labels.geometry;
    lo_ = {static_cast<long>(g.size[0]), static_cast<long>(g.size[1]), static_cast<long>(g.size[2])};
    Index3 hi{-1, -1, -1};
    for (std::size_t k = 0; k < g.size[2]; ++k)
      for (std::size_t j = 0; j < g.size[1]; ++j)
        for (std::size_t i = 0; i < g.size[0]; ++i)
          if (labels.value(g.linear(i, j, k)) == value) {
            const Index3 p{static_cast<long>(i), static_cast<long>(j), static_cast<long>(k)};
            for (int a = 0; a < 3; ++a) lo_[a] = std::min(lo_[a], p[a]), hi[a] = std::max(hi[a], p[a]);
          }
    if (hi[0] < 0) return;
    for (int a = 0; a < 3; ++a) {
      lo_[a] -= 1;  // the grid of cells: lo - 1 .. hi, one more centre than cells along each axis
      cells_[a] = hi[a] - lo_[a] + 1;
    }
    inside_.assign(static_cast<std::size_t>((cells_[0] + 1) * (cells_[1] + 1) * (cells_[2] + 1)), 0);
    for (long k = 0; k <= cells_[2]; ++k)
      for (long j = 0; j <= cells_[1]; ++j)
        for (long i = 0; i <= cells_[0]; ++i) {
          const Index3 p{i + lo_[0], j + lo_[1], k + lo_[2]};
          bool in = true;
          for (int a = 0; a < 3; ++a) in = in && p[a] >= 0 && p[a] < static_cast<long>(size_[a]);
          inside_[centre({i, j, k})] =
              in && labels.value(g.linear(static_cast<std::size_t>(p[0]), static_cast<std::size_t>(p[1]),
                                          static_cast<std::size_t>(p[2]))) == value;
        }
  }
  bool empty() const { return inside_.empty(); }
  const Index3& cells() const { return cells_; }
  const Index3& first_cell() const { return lo_; }  // in the volume's index space
  // Grid coordinates: centres and cells from 0 (the volume's lo_ - 1 .. hi).
  bool inside(const Index3& c) const { return inside_[centre(c)] != 0; }
  std::size_t cell(const Index3& c) const {
    return static_cast<std::size_t>(c[0] + cells_[0] * (c[1] + cells_[1] * c[2]));
  }
  std::size_t cell_count() const { return static_cast<std::size_t>(cells_[0] * cells_[1] * cells_[2]); }

 private:
  std::size_t centre(const Index3& c) const {
    return static_cast<std::size_t>(c[0] + (cells_[0] + 1) * (c[1] + (cells_[1] + 1) * c[2]));
  }
  std::array<std::size_t, 3> size_;
  Index3 lo_{}, cells_{};
  std::vector<std::uint8_t> inside_;
};

// Surface-net vertices and quads, in millimetres along the index axes from voxel (0, 0, 0).
struct Net {
  std::vector<Eigen::Vector3d> position;
  std::vector<Eigen::Vector3d> cell_low, cell_high;  // each vertex's cell, the box it must stay in
  std::vector<std::array<std::uint32_t, 4>> quads;   // counter-clockwise seen from outside
};

Net extract(const Mask& mask, const Eigen::Vector3d& spacing) {
  Net net;
  const Index3& n = mask.cells();
  std::vector<std::int32_t> vertex_of(mask.cell_count(), -1);
  for (long k = 0; k < n[2]; ++k)
    for (long j = 0; j < n[1]; ++j)
      for (long i = 0; i < n[0]; ++i) {
        // The cell's edges that the boundary crosses; the vertex starts at their midpoints' mean.
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        int crossings = 0;
        for (int a = 0; a < 3; ++a) {
          const int u = (a + 1) % 3, v = (a + 2) % 3;
          for (int du = 0; du < 2; ++du)
            for (int dv = 0; dv < 2; ++dv) {
              Index3 p{i, j, k};
              p[u] += du;
              p[v] += dv;
              Index3 q = p;
              q[a] += 1;
              if (mask.inside(p) == mask.inside(q)) continue;
              Eigen::Vector3d mid(static_cast<double>(p[0]), static_cast<double>(p[1]), static_cast<double>(p[2]));
              mid[a] += 0.5;
              sum += mid;
              ++crossings;
            }
        }
        if (crossings == 0) continue;
        const Eigen::Vector3d origin(static_cast<double>(i + mask.first_cell()[0]),
                                     static_cast<double>(j + mask.first_cell()[1]),
                                     static_cast<double>(k + mask.first_cell()[2]));
        const Eigen::Vector3d low(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k));
        vertex_of[mask.cell({i, j, k})] = static_cast<std::int32_t>(net.position.size());
        net.position.push_back((sum / crossings - low + origin).cwiseProduct(spacing));
        net.cell_low.push_back(origin.cwiseProduct(spacing));
        net.cell_high.push_back((origin + Eigen::Vector3d::Ones()).cwiseProduct(spacing));
      }
  // One quad per crossed edge, joining the four cells around it. For the edge along axis a from
  // centre p, the cells are p - e_u - e_v, p - e_v, p, p - e_u (u, v the next axes in cyclic
  // order): counter-clockwise seen from +a, outwards when p is the inside end. Centres on the
  // grid's low faces are outside, so an edge that crosses has p[u], p[v] >= 1.
  for (long k = 0; k < n[2]; ++k)
    for (long j = 0; j < n[1]; ++j)
      for (long i = 0; i < n[0]; ++i)
        for (int a = 0; a < 3; ++a) {
          const Index3 p{i, j, k};
          Index3 q = p;
          q[a] += 1;
          if (mask.inside(p) == mask.inside(q)) continue;
          const int u = (a + 1) % 3, v = (a + 2) % 3;
          std::array<std::uint32_t, 4> quad{};
          const int offsets[4][2] = {{-1, -1}, {0, -1}, {0, 0}, {-1, 0}};
          for (int c = 0; c < 4; ++c) {
            Index3 cell = p;
            cell[u] += offsets[c][0];
            cell[v] += offsets[c][1];
            quad[static_cast<std::size_t>(c)] = static_cast<std::uint32_t>(vertex_of[mask.cell(cell)]);
          }
          if (!mask.inside(p)) std::reverse(quad.begin(), quad.end());
          net.quads.push_back(quad);
        }
  return net;
}

// Taubin's smoothing (1995): a Laplacian step of lambda towards the neighbours' mean, then one of
// mu < -lambda away from it, which removes the staircase's high frequencies without the shrinking
// plain Laplacian smoothing causes; each vertex kept in its cell.
void smooth(Net& net, int iterations) {
  const std::size_t n = net.position.size();
  std::vector<std::vector<std::uint32_t>> neighbours(n);
  for (const auto& q : net.quads)
    for (std::size_t c = 0; c < 4; ++c) {
      neighbours[q[c]].push_back(q[(c + 1) % 4]);
      neighbours[q[(c + 1) % 4]].push_back(q[c]);
    }
  for (auto& list : neighbours) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
  }
  std::vector<Eigen::Vector3d> next(n);
  for (int it = 0; it < 2 * iterations; ++it) {
    const double factor = it % 2 == 0 ? 0.5 : -0.53;
    for (std::size_t v = 0; v < n; ++v) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const std::uint32_t w : neighbours[v]) mean += net.position[w];
      mean /= static_cast<double>(neighbours[v].size());
      next[v] =
          (net.position[v] + factor * (mean - net.position[v])).cwiseMax(net.cell_low[v]).cwiseMin(net.cell_high[v]);
    }
    net.position.swap(next);
  }
}

void compute_normals(TriangleMesh& mesh) {
  mesh.normals.assign(mesh.positions_mm.size(), Eigen::Vector3f::Zero());
  for (std::size_t t = 0; t < mesh.indices.size(); t += 3) {
    const Eigen::Vector3f& a = mesh.positions_mm[mesh.indices[t]];
    const Eigen::Vector3f& b = mesh.positions_mm[mesh.indices[t + 1]];
    const Eigen::Vector3f& c = mesh.positions_mm[mesh.indices[t + 2]];
    const Eigen::Vector3f area_normal = (b - a).cross(c - a);
    for (std::size_t k = 0; k < 3; ++k) mesh.normals[mesh.indices[t + k]] += area_normal;
  }
  // A vertex whose triangles all have zero area (cells squeezed flat by the constraint) has no
  // normal of its own; any unit vector keeps the shader's normalize() finite.
  for (auto& n : mesh.normals) n = n.norm() > 0 ? n.normalized() : Eigen::Vector3f::UnitZ();
}

// Drops the vertices no triangle uses after decimation, renumbering the triangles.
void compact(TriangleMesh& mesh) {
  std::vector<std::uint32_t> remap(mesh.positions_mm.size(), UINT32_MAX);
  std::vector<Eigen::Vector3f> kept;
  for (auto& index : mesh.indices) {
    if (remap[index] == UINT32_MAX) {
      remap[index] = static_cast<std::uint32_t>(kept.size());
      kept.push_back(mesh.positions_mm[index]);
    }
    index = remap[index];
  }
  mesh.positions_mm.swap(kept);
}

}  // namespace

Result<LabelSurface> label_surface(const Volume& labels, std::uint16_t value, const LabelSurfaceOptions& options) {
  const auto counts = count_labels(labels);
  if (!counts) return counts.error();
  if (options.smoothing_iterations < 0) return invalid("smoothing iterations must not be negative");
  const Mask mask(labels, value);
  if (mask.empty()) return invalid("no voxel has label " + std::to_string(value) + ", so it has no surface");
  const VolumeGeometry& g = labels.geometry;
  Net net = extract(mask, g.spacing_mm);
  smooth(net, options.smoothing_iterations);

  LabelSurface surface;
  TriangleMesh& mesh = surface.mesh;
  mesh.positions_mm.reserve(net.position.size());
  for (const auto& p : net.position) mesh.positions_mm.push_back((g.origin_mm + g.direction * p).cast<float>());
  // A left-handed index frame (det D = -1) mirrors the quads' turn.
  const bool mirrored = g.direction.determinant() < 0;
  for (const auto& q : net.quads) {
    // Split along the shorter diagonal: the better-shaped pair of triangles.
    const bool diagonal02 = (net.position[q[0]] - net.position[q[2]]).squaredNorm() <=
                            (net.position[q[1]] - net.position[q[3]]).squaredNorm();
    const std::array<std::uint32_t, 6> t = diagonal02
                                               ? std::array<std::uint32_t, 6>{q[0], q[1], q[2], q[0], q[2], q[3]}
                                               : std::array<std::uint32_t, 6>{q[0], q[1], q[3], q[1], q[2], q[3]};
    for (std::size_t c = 0; c < 6; c += 3) {
      mesh.indices.push_back(t[c]);
      mesh.indices.push_back(mirrored ? t[c + 2] : t[c + 1]);
      mesh.indices.push_back(mirrored ? t[c + 1] : t[c + 2]);
    }
  }
  surface.extracted_triangles = mesh.triangle_count();
  if (options.triangle_budget > 0 && mesh.triangle_count() > options.triangle_budget) {
    std::vector<std::uint32_t> decimated(mesh.indices.size());
    float relative_error = 0;
    decimated.resize(meshopt_simplify(decimated.data(), mesh.indices.data(), mesh.indices.size(),
                                      mesh.positions_mm.front().data(), mesh.positions_mm.size(),
                                      sizeof(Eigen::Vector3f), 3 * options.triangle_budget,
                                      /*target_error=*/1.0f, 0, &relative_error));
    surface.decimation_error_mm =
        relative_error *
        meshopt_simplifyScale(mesh.positions_mm.front().data(), mesh.positions_mm.size(), sizeof(Eigen::Vector3f));
    mesh.indices.swap(decimated);
    compact(mesh);
  }
  compute_normals(mesh);
  return surface;
}

}  // namespace lapnav::core
