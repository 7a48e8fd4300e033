#include "lapnav/core/registration/marker_detection.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "lapnav/core/sentence.hpp"

namespace lapnav::core::registration {
namespace {

struct Component {
  std::vector<std::size_t> voxels;  // linear indices
};

// 26-connected component containing `seed`, marking its voxels as visited.
Component flood(const VolumeGeometry& g, const std::vector<char>& above, std::vector<char>& visited, std::size_t seed) {
  Component c;
  std::vector<std::size_t> stack{seed};
  visited[seed] = 1;
  const auto nx = static_cast<long>(g.size[0]), ny = static_cast<long>(g.size[1]), nz = static_cast<long>(g.size[2]);
  while (!stack.empty()) {
    const std::size_t v = stack.back();
    stack.pop_back();
    c.voxels.push_back(v);
    const long i = static_cast<long>(v % g.size[0]), j = static_cast<long>(v / g.size[0] % g.size[1]),
               k = static_cast<long>(v / (g.size[0] * g.size[1]));
    for (long dk = -1; dk <= 1; ++dk)
      for (long dj = -1; dj <= 1; ++dj)
        for (long di = -1; di <= 1; ++di) {
          const long a = i + di, b = j + dj, e = k + dk;
          if (a < 0 || b < 0 || e < 0 || a >= nx || b >= ny || e >= nz) continue;
          const std::size_t w =
              g.linear(static_cast<std::size_t>(a), static_cast<std::size_t>(b), static_cast<std::size_t>(e));
          if (above[w] && !visited[w]) {
            visited[w] = 1;
            stack.push_back(w);
          }
        }
  }
  return c;
}

Eigen::Vector3d index_of(const VolumeGeometry& g, std::size_t v) {
  return {static_cast<double>(v % g.size[0]), static_cast<double>(v / g.size[0] % g.size[1]),
          static_cast<double>(v / (g.size[0] * g.size[1]))};
}

// The first moment of the marker's contrast over the component and the voxels around it:
// weights (value - background)+, the background the median of that shell. Partial-volume
// voxels at the rim, below the threshold, count by how much of them the marker fills, which
// keeps the centre unbiased however few slices the marker spans.
Eigen::Vector3d centroid(const Volume& ct, const Component& c) {
  const VolumeGeometry& g = ct.geometry;
  std::vector<std::size_t> region = c.voxels;
  for (const std::size_t v : c.voxels) {
    const Eigen::Vector3d ijk = index_of(g, v);
    for (int dk = -1; dk <= 1; ++dk)
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const Eigen::Vector3d n = ijk + Eigen::Vector3d(di, dj, dk);
          if ((n.array() < 0).any() || n.x() >= static_cast<double>(g.size[0]) ||
              n.y() >= static_cast<double>(g.size[1]) || n.z() >= static_cast<double>(g.size[2]))
            continue;
          region.push_back(g.linear(static_cast<std::size_t>(n.x()), static_cast<std::size_t>(n.y()),
                                    static_cast<std::size_t>(n.z())));
        }
  }
  std::sort(region.begin(), region.end());
  region.erase(std::unique(region.begin(), region.end()), region.end());
  std::vector<std::size_t> inside = c.voxels;
  std::sort(inside.begin(), inside.end());
  std::vector<double> shell;
  for (const std::size_t v : region)
    if (!std::binary_search(inside.begin(), inside.end(), v)) shell.push_back(ct.value(v));
  double background = 0;
  if (!shell.empty()) {
    std::nth_element(shell.begin(), shell.begin() + static_cast<long>(shell.size() / 2), shell.end());
    background = shell[shell.size() / 2];
  }
  double weight = 0;
  Eigen::Vector3d weighted = Eigen::Vector3d::Zero();
  for (const std::size_t v : region) {
    const double w = std::max(0.0, ct.value(v) - background);
    weighted += w * index_of(g, v);
    weight += w;
  }
  return weighted / weight;  // > 0: the component lies above the threshold, hence above its surroundings' median
}

MarkerCandidate measure(const Volume& ct, const Component& c, const MarkerDetectionOptions& o) {
  const VolumeGeometry& g = ct.geometry;
  MarkerCandidate m;
  m.voxels = c.voxels.size();
  m.volume_mm3 = static_cast<double>(m.voxels) * g.spacing_mm.prod();
  m.diameter_mm = std::cbrt(6 * m.volume_mm3 / std::numbers::pi);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const std::size_t v : c.voxels) {
    m.peak = std::max(m.peak, ct.value(v));
    mean += index_of(g, v);
  }
  mean /= static_cast<double>(m.voxels);
  m.centre_mm = g.physical(mean);
  // Spatial covariance in mm, each voxel a uniform box.
  const Eigen::Matrix3d axes = g.direction * g.spacing_mm.asDiagonal();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const std::size_t v : c.voxels) {
    const Eigen::Vector3d d = axes * (index_of(g, v) - mean);
    covariance += d * d.transpose();
  }
  covariance /= static_cast<double>(m.voxels);
  covariance += g.direction * (g.spacing_mm.cwiseAbs2() / 12.0).asDiagonal() * g.direction.transpose();
  const Eigen::Vector3d eigenvalues = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance).eigenvalues();
  m.elongation = std::sqrt(eigenvalues[2] / eigenvalues[0]);

  const double low = o.diameter_mm * (1 - o.size_tolerance), high = o.diameter_mm * (1 + o.size_tolerance);
  if (m.diameter_mm < low)
    m.verdict = sentence("too small: %.1f mm across, a marker is at least %.1f", m.diameter_mm, low);
  else if (m.diameter_mm > high)
    m.verdict = sentence("too large: %.1f mm across, a marker is at most %.1f", m.diameter_mm, high);
  else if (m.elongation > o.max_elongation)
    m.verdict =
        sentence("not compact: %.1f times longer than wide, a marker at most %.1f", m.elongation, o.max_elongation);
  else {
    m.accepted = true;
    m.verdict = "marker";
    m.centre_mm = g.physical(centroid(ct, c));
  }
  return m;
}

}  // namespace

MarkerDetection detect_markers(const Volume& ct, const MarkerDetectionOptions& options) {
  const VolumeGeometry& g = ct.geometry;
  const std::size_t n = g.voxel_count();
  std::vector<char> above(n), visited(n, 0);
  for (std::size_t v = 0; v < n; ++v) above[v] = ct.value(v) > options.threshold;
  const double marker_mm3 = std::numbers::pi / 6 * std::pow(options.diameter_mm, 3);
  const auto speck_voxels = static_cast<std::size_t>(options.speck_fraction * marker_mm3 / g.spacing_mm.prod());
  MarkerDetection found;
  for (std::size_t v = 0; v < n; ++v) {
    if (!above[v] || visited[v]) continue;
    const Component c = flood(g, above, visited, v);
    if (c.voxels.size() < std::max<std::size_t>(speck_voxels, 1))
      ++found.specks;
    else
      found.candidates.push_back(measure(ct, c, options));
  }
  return found;
}

}  // namespace lapnav::core::registration
