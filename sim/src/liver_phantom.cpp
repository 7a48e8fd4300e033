#include "lapnav/sim/liver_phantom.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>

namespace lapnav::sim {

double Capsule::distance_mm(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d ab = b_mm - a_mm;
  const double t = std::clamp((p - a_mm).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (p - (a_mm + t * ab)).norm() - radius_mm;
}

namespace {

// Calls paint(linear index, point) for every voxel whose centre lies in the box [lo, hi] (mm).
void for_each_voxel_in(const core::VolumeGeometry& g, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                       const std::function<void(std::size_t, const Eigen::Vector3d&)>& paint) {
  std::array<std::size_t, 3> first{}, last{};
  for (int a = 0; a < 3; ++a) {
    const auto axis = static_cast<std::size_t>(a);
    // The phantom's grid is axis-aligned (direction identity), so a box maps to an index box.
    const double from = std::ceil((lo[a] - g.origin_mm[a]) / g.spacing_mm[a]),
                 to = std::floor((hi[a] - g.origin_mm[a]) / g.spacing_mm[a]);
    first[axis] = static_cast<std::size_t>(std::clamp(from, 0.0, static_cast<double>(g.size[axis])));
    last[axis] = static_cast<std::size_t>(std::clamp(to + 1, 0.0, static_cast<double>(g.size[axis])));
  }
  for (std::size_t k = first[2]; k < last[2]; ++k)
    for (std::size_t j = first[1]; j < last[1]; ++j)
      for (std::size_t i = first[0]; i < last[0]; ++i)
        paint(g.linear(i, j, k),
              g.physical(Eigen::Vector3d(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k))));
}

}  // namespace

LiverPhantom make_liver_phantom(const LiverPhantomOptions& options) {
  core::VolumeGeometry g;
  g.size = options.size;
  g.spacing_mm = options.spacing_mm;
  const Eigen::Vector3d extent(static_cast<double>(g.size[0] - 1) * g.spacing_mm[0],
                               static_cast<double>(g.size[1] - 1) * g.spacing_mm[1],
                               static_cast<double>(g.size[2] - 1) * g.spacing_mm[2]);
  const Eigen::Vector3d centre(0, -30, -140);  // a scanner's table centre, not the origin
  g.origin_mm = centre - extent / 2;

  LiverPhantom p;
  p.ct = core::Volume::zeros(g, core::VoxelType::int16);
  p.ct.units = "HU";
  p.labels = core::Volume::zeros(g, core::VoxelType::uint8);
  p.table.labels = {{liver, "liver", {190, 110, 90}, 0.25},
                    {portal_vein, "portal vein", {150, 70, 220}, 0.9},
                    {hepatic_vein, "hepatic veins", {50, 120, 235}, 0.9},
                    {tumour, "tumour", {245, 205, 40}, 0.9}};
  // LPS: the patient's right is -x, anterior -y, superior +z.
  const Eigen::Vector3d L = centre + Eigen::Vector3d(-55, -10, 15);
  p.liver_centre_mm = L;
  const Eigen::Vector3d hilum = L + Eigen::Vector3d(5, 5, -20);
  const Eigen::Vector3d right_branch = L + Eigen::Vector3d(-40, 5, -5), left_branch = L + Eigen::Vector3d(35, -5, 0);
  const Eigen::Vector3d cava = L + Eigen::Vector3d(10, 40, 50);
  p.vessels = {
      {L + Eigen::Vector3d(20, 20, -70), hilum, 7, portal_vein},  // the trunk, entering from below
      {hilum, right_branch, 5, portal_vein},
      {right_branch, L + Eigen::Vector3d(-65, -20, 20), 3, portal_vein},
      {right_branch, L + Eigen::Vector3d(-60, 25, -25), 3, portal_vein},
      {hilum, left_branch, 4.5, portal_vein},
      {left_branch, L + Eigen::Vector3d(62, -20, 12), 2.5, portal_vein},
      {cava, L + Eigen::Vector3d(-55, 0, 30), 4, hepatic_vein},
      {cava, L + Eigen::Vector3d(-5, -30, 25), 3.5, hepatic_vein},
      {cava, L + Eigen::Vector3d(45, -10, 28), 3, hepatic_vein},
  };
  p.tumour_centre_mm = L + Eigen::Vector3d(-35, -25, -25);
  p.tumour_radius_mm = 14;

  // Labels, painted in order: the liver, its vessels, the tumour.
  auto labels = p.labels.voxels<std::uint8_t>();
  const Eigen::Vector3d axes(85, 70, 75);
  for_each_voxel_in(g, L - axes, L + axes, [&](std::size_t i, const Eigen::Vector3d& x) {
    const Eigen::Vector3d d = x - L;
    // The left lobe (+x) tapers: its other two semi-axes shrink by up to 45 %.
    const double taper = 1 - 0.45 * std::clamp(d.x() / axes.x(), 0.0, 1.0);
    const Eigen::Vector3d q(d.x() / axes.x(), d.y() / (axes.y() * taper), d.z() / (axes.z() * taper));
    if (q.squaredNorm() <= 1) labels[i] = liver;
  });
  for (const Capsule& c : p.vessels) {
    const Eigen::Vector3d r = Eigen::Vector3d::Constant(c.radius_mm);
    for_each_voxel_in(g, c.a_mm.cwiseMin(c.b_mm) - r, c.a_mm.cwiseMax(c.b_mm) + r,
                      [&](std::size_t i, const Eigen::Vector3d& x) {
                        if (c.distance_mm(x) <= 0) labels[i] = static_cast<std::uint8_t>(c.label);
                      });
  }
  const Eigen::Vector3d tr = Eigen::Vector3d::Constant(p.tumour_radius_mm);
  for_each_voxel_in(g, p.tumour_centre_mm - tr, p.tumour_centre_mm + tr, [&](std::size_t i, const Eigen::Vector3d& x) {
    if ((x - p.tumour_centre_mm).norm() <= p.tumour_radius_mm) labels[i] = tumour;
  });

  // The CT: the body's cross-section, the labelled organs' values, noise.
  std::mt19937 rng(options.seed);
  std::normal_distribution<double> noise(0, options.noise_hu);
  auto ct = p.ct.voxels<std::int16_t>();
  const double organ_hu[] = {0, 100, 180, 160, 45};
  for (std::size_t k = 0; k < g.size[2]; ++k)
    for (std::size_t j = 0; j < g.size[1]; ++j)
      for (std::size_t i = 0; i < g.size[0]; ++i) {
        const std::size_t n = g.linear(i, j, k);
        const Eigen::Vector3d x =
            g.physical(Eigen::Vector3d(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k))) -
            centre;
        const double body = std::pow(x.x() / 160, 2) + std::pow(x.y() / 120, 2);
        const double inner = std::pow(x.x() / 150, 2) + std::pow(x.y() / 110, 2);
        const bool spine = std::hypot(x.x(), x.y() - 85) <= 18;
        double hu = body > 1 ? -1000 : inner > 1 ? -100 : spine ? 700 : 40;
        if (labels[n] != 0) hu = organ_hu[labels[n]];
        ct[n] = static_cast<std::int16_t>(std::lround(std::clamp(hu + noise(rng), -1024.0, 3071.0)));
      }
  return p;
}

}  // namespace lapnav::sim
