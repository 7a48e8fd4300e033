// The simulated patient (sim/liver_phantom.hpp) against the shapes it is made from.
#include "lapnav/sim/liver_phantom.hpp"

#include "lapnav/core/volume/label_surface.hpp"
#include "lapnav/core/volume/nearest_surface.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace lapnav::sim {
namespace {

LiverPhantom coarse() { return make_liver_phantom(LiverPhantomOptions::coarse()); }

TEST(LiverPhantom, LabelsHaveTheirShapesVolumesAndHounsfieldUnits) {
  const LiverPhantom p = coarse();
  const auto& g = p.labels.geometry;
  const auto labels = p.labels.voxels<std::uint8_t>();
  const auto ct = p.ct.voxels<std::int16_t>();
  double count[5] = {}, hu[5] = {};
  for (std::size_t n = 0; n < labels.size(); ++n) {
    count[labels[n]] += 1;
    hu[labels[n]] += ct[n];
  }
  const double tumour_ml = 4.0 / 3.0 * std::numbers::pi * std::pow(p.tumour_radius_mm, 3) / 1000;
  EXPECT_NEAR(count[tumour] * g.voxel_volume_ml(), tumour_ml, 0.05 * tumour_ml);
  // A liver of 1.2 to 2 litres, as an adult's; vessels a few per cent of it.
  EXPECT_GT(count[liver] * g.voxel_volume_ml(), 1200);
  EXPECT_LT(count[liver] * g.voxel_volume_ml(), 2000);
  EXPECT_GT(count[portal_vein], 0.01 * count[liver]);
  EXPECT_GT(count[hepatic_vein], 0.005 * count[liver]);
  const double expected_hu[] = {0, 100, 180, 160, 45};
  for (int l = 1; l <= 4; ++l) EXPECT_NEAR(hu[l] / count[l], expected_hu[l], 1.5) << l;  // 8 HU noise, averaged
  // Every vessel voxel lies on its capsule; a voxel well inside a vessel is labelled so.
  for (std::size_t k = 0; k < g.size[2]; k += 3)
    for (std::size_t j = 0; j < g.size[1]; ++j)
      for (std::size_t i = 0; i < g.size[0]; ++i) {
        const Eigen::Vector3d x =
            g.physical(Eigen::Vector3d(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)));
        const std::uint8_t l = labels[g.linear(i, j, k)];
        double nearest = 1e9;
        for (const Capsule& c : p.vessels) nearest = std::min(nearest, c.distance_mm(x));
        if (l == portal_vein || l == hepatic_vein) {
          ASSERT_LE(nearest, 0) << i << "," << j << "," << k;
        }
        if ((x - p.tumour_centre_mm).norm() > p.tumour_radius_mm && nearest < -0.01) {
          ASSERT_TRUE(l == portal_vein || l == hepatic_vein) << i << "," << j << "," << k;
        }
      }
  EXPECT_EQ(p.table.labels.size(), 4u);
  EXPECT_EQ(p.ct.units, "HU");
}

TEST(LiverPhantom, DistanceToTheVesselMeshIsTheDistanceToTheVesselWalls) {
  // What the HUD will say for an instrument's tip: the portal vein's mesh against the capsules
  // it was voxelised from (2 mm voxels; the surface lies within a voxel of the segmentation).
  const LiverPhantom p = coarse();
  const auto portal = core::label_surface(p.labels, portal_vein);
  ASSERT_TRUE(portal);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-60, 60);
  for (int i = 0; i < 30; ++i) {
    const Eigen::Vector3d tip = p.liver_centre_mm + Eigen::Vector3d(u(rng), u(rng), u(rng));
    double wall = 1e9;
    for (const Capsule& c : p.vessels)
      if (c.label == portal_vein) wall = std::min(wall, c.distance_mm(tip));
    if (wall < 1) continue;  // inside or at the wall: the segmentation's staircase decides
    const auto q = core::nearest_surface_point(portal.value().mesh, tip);
    ASSERT_TRUE(q);
    EXPECT_NEAR(q->distance_mm, wall, 1.2) << tip.transpose();
  }
}

TEST(LiverPhantom, CapsuleDistanceIsToTheWall) {
  const Capsule c{{0, 0, 0}, {10, 0, 0}, 2, portal_vein};
  EXPECT_DOUBLE_EQ(c.distance_mm({5, 0, 0}), -2);
  EXPECT_DOUBLE_EQ(c.distance_mm({5, 5, 0}), 3);
  EXPECT_DOUBLE_EQ(c.distance_mm({-3, 4, 0}), 3);  // beyond an end: to the cap
}

}  // namespace
}  // namespace lapnav::sim
