// Skin-marker detection in a CT against a synthetic CT whose truth is known: spheres
// rendered with partial volume (each voxel's value is the fraction of it inside the sphere,
// from 5x5x5 sub-samples) on noisy soft tissue, in an oblique, anisotropic voxel grid, with
// bone, a rod and specks that must not be taken for markers.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "lapnav/core/registration/marker_detection.hpp"

namespace lapnav::core::registration {
namespace {

constexpr double tissue_hu = 40, marker_hu = 2500, noise_hu = 15;

struct Phantom {
  Volume ct;
  std::vector<Eigen::Vector3d> markers_mm;
};

VolumeGeometry clinical_grid() {
  VolumeGeometry g;
  g.size = {96, 96, 40};
  g.spacing_mm = {0.7, 0.7, 2.0};
  g.origin_mm = {-150, -300, -200};
  g.direction = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 0.3, 1).normalized()).toRotationMatrix();
  return g;
}

// Adds `value` times the fraction of each voxel inside `inside` (a predicate on index space).
template <class Inside>
void paint(Volume& ct, std::vector<double>& field, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double value,
           Inside inside) {
  const auto& g = ct.geometry;
  constexpr int sub = 5;
  for (long k = std::max(0L, std::lround(std::floor(lo.z())));
       k <= std::min<long>(g.size[2] - 1, std::lround(std::ceil(hi.z()))); ++k)
    for (long j = std::max(0L, std::lround(std::floor(lo.y())));
         j <= std::min<long>(g.size[1] - 1, std::lround(std::ceil(hi.y()))); ++j)
      for (long i = std::max(0L, std::lround(std::floor(lo.x())));
           i <= std::min<long>(g.size[0] - 1, std::lround(std::ceil(hi.x()))); ++i) {
        int in = 0;
        for (int c = 0; c < sub; ++c)
          for (int b = 0; b < sub; ++b)
            for (int a = 0; a < sub; ++a)
              in += inside(Eigen::Vector3d(static_cast<double>(i) + (a + 0.5) / sub - 0.5,
                                           static_cast<double>(j) + (b + 0.5) / sub - 0.5,
                                           static_cast<double>(k) + (c + 0.5) / sub - 0.5));
        field[g.linear(static_cast<std::size_t>(i), static_cast<std::size_t>(j), static_cast<std::size_t>(k))] +=
            value * in / (sub * sub * sub);
      }
}

void add_sphere(Volume& ct, std::vector<double>& field, const Eigen::Vector3d& centre_mm, double diameter_mm,
                double value) {
  const auto& g = ct.geometry;
  const Eigen::Vector3d c = g.index(centre_mm),
                        reach = Eigen::Vector3d::Constant(diameter_mm / 2 + 1).cwiseQuotient(g.spacing_mm);
  paint(ct, field, c - reach, c + reach, value,
        [&](const Eigen::Vector3d& ijk) { return (g.physical(ijk) - centre_mm).norm() <= diameter_mm / 2; });
}

constexpr double skin_j = 47.5;  // on_skin: air (-1000 HU) below this row, tissue above

Phantom make_phantom(unsigned seed, std::size_t markers, bool on_skin = false) {
  Phantom p;
  p.ct = Volume::zeros(clinical_grid(), VoxelType::int16);
  const auto& g = p.ct.geometry;
  std::vector<double> field(g.voxel_count(), tissue_hu);
  if (on_skin)
    for (std::size_t v = 0; v < field.size(); ++v)
      if (static_cast<double>(v / g.size[0] % g.size[1]) < skin_j) field[v] = -1000;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> where(12, 80), slice(5, 34), jitter(0, 1);
  for (std::size_t m = 0; m < markers; ++m) {
    // Apart from each other and the bone; positions not on the voxel lattice. On the skin: in
    // the air, touching it.
    const Eigen::Vector3d ijk(where(rng) + jitter(rng),
                              on_skin ? skin_j - 2.0 / g.spacing_mm[1] : where(rng) + jitter(rng),
                              slice(rng) + jitter(rng));
    const Eigen::Vector3d at = g.physical(ijk);
    bool clear = (ijk.head<2>() - Eigen::Vector2d(20, 20)).norm() > 14;
    for (const auto& q : p.markers_mm) clear = clear && (q - at).norm() > 10;
    if (!clear) {
      --m;
      continue;
    }
    p.markers_mm.push_back(at);
    add_sphere(p.ct, field, at, 4.0, marker_hu - (on_skin ? -1000 : tissue_hu));
  }
  // Bone: a block far larger than a marker.
  paint(p.ct, field, {12, 12, 2}, {28, 28, 30}, 1800, [](const Eigen::Vector3d& ijk) {
    return ijk.x() > 12 && ijk.x() < 28 && ijk.y() > 12 && ijk.y() < 28 && ijk.z() > 2 && ijk.z() < 30;
  });
  std::normal_distribution<double> noise(0, noise_hu);
  auto voxels = p.ct.voxels<std::int16_t>();
  for (std::size_t v = 0; v < field.size(); ++v)
    voxels[v] = static_cast<std::int16_t>(std::lround(field[v] + noise(rng)));
  return p;
}

// The candidate nearest `truth`, or null.
const MarkerCandidate* nearest(const MarkerDetection& d, const Eigen::Vector3d& truth) {
  const MarkerCandidate* best = nullptr;
  for (const auto& c : d.candidates)
    if (!best || (c.centre_mm - truth).norm() < (best->centre_mm - truth).norm()) best = &c;
  return best;
}

// Over 40 markers in 8 phantoms, the RMS and worst error in index units (voxels) along each axis.
std::pair<Eigen::Vector3d, Eigen::Vector3d> centre_errors(bool on_skin) {
  Eigen::Vector3d squared = Eigen::Vector3d::Zero(), worst = Eigen::Vector3d::Zero();
  int n = 0;
  for (unsigned seed = 1; seed <= 8; ++seed) {
    const Phantom p = make_phantom(seed, 5, on_skin);
    const MarkerDetection d = detect_markers(p.ct, {});
    std::size_t accepted = 0;
    for (const auto& c : d.candidates) accepted += c.accepted;
    EXPECT_EQ(accepted, p.markers_mm.size()) << "seed " << seed;
    for (const auto& truth : p.markers_mm) {
      const MarkerCandidate* c = nearest(d, truth);
      if (!c || !c->accepted) {
        ADD_FAILURE() << "seed " << seed << ": no marker found near the truth";
        continue;
      }
      // The volume above the threshold: a marker in air loses more of its rim to it.
      EXPECT_NEAR(c->diameter_mm, 4.0, on_skin ? 0.8 : 0.6);
      EXPECT_NEAR(c->peak, marker_hu, 4 * noise_hu + 1);
      const Eigen::Vector3d error = (p.ct.geometry.index(c->centre_mm) - p.ct.geometry.index(truth)).cwiseAbs();
      squared += error.cwiseAbs2();
      worst = worst.cwiseMax(error);
      ++n;
    }
  }
  const Eigen::Vector3d rms = (squared / std::max(n, 1)).cwiseSqrt();
  std::printf("marker centres%s, RMS error in voxels along i, j, k: %.3f %.3f %.3f (worst %.3f %.3f %.3f)\n",
              on_skin ? " on the skin" : "", rms.x(), rms.y(), rms.z(), worst.x(), worst.y(), worst.z());
  return {rms, worst};
}

// Sub-voxel: a centroid of whole voxels would be off by up to half a voxel (RMS 0.29).
TEST(MarkerDetection, FindsEachMarkerAtItsCentreWithinAFractionOfAVoxel) {
  const auto [rms, worst] = centre_errors(false);
  EXPECT_LT(rms.maxCoeff(), 0.05);
  EXPECT_LT(worst.maxCoeff(), 0.1);
}

// A skin marker sits in air, touching tissue: the background is not uniform, and the tissue in
// the shell, weighted against the air's median, pulls the centre towards the skin (along j
// here) by about 0.2 voxels (0.14 mm), well under an EM tracker's localisation error. Along the
// skin the centre stays as good as in uniform tissue.
TEST(MarkerDetection, MarkersOnTheSkinStaySubVoxel) {
  const auto [rms, worst] = centre_errors(true);
  EXPECT_LT(std::max(rms.x(), rms.z()), 0.05);
  EXPECT_LT(rms.y(), 0.25);
  EXPECT_LT(worst.maxCoeff(), 0.35);
}

TEST(MarkerDetection, RejectsBoneRodsAndSpecksWithTheReason) {
  Phantom p = make_phantom(11, 2);
  const auto& g = p.ct.geometry;
  std::vector<double> extra(g.voxel_count(), 0);
  // A rod 2 mm thick and 16 mm long along i, beyond where the markers lie: the volume of a
  // 4.6 mm sphere, but not round.
  const Eigen::Vector3d rod_start = g.physical(Eigen::Vector3d(55, 90, 30));
  const Eigen::Vector3d rod_axis = g.direction.col(0);
  paint(p.ct, extra, {52, 87, 28}, {82, 93, 33}, marker_hu, [&](const Eigen::Vector3d& ijk) {
    const Eigen::Vector3d d = g.physical(ijk) - rod_start;
    const double along = d.dot(rod_axis);
    return along >= 0 && along <= 16 && (d - along * rod_axis).norm() <= 1;
  });
  auto voxels = p.ct.voxels<std::int16_t>();
  for (std::size_t v = 0; v < extra.size(); ++v)
    voxels[v] = static_cast<std::int16_t>(voxels[v] + std::lround(extra[v]));
  voxels[g.linear(90, 90, 38)] = 3000;  // a speck
  const MarkerDetection d = detect_markers(p.ct, {});
  bool bone = false, rod = false;
  std::size_t accepted = 0;
  for (const auto& c : d.candidates) {
    accepted += c.accepted;
    bone = bone || c.verdict.starts_with("too large");
    rod = rod || c.verdict.starts_with("not compact");
  }
  EXPECT_TRUE(bone);
  EXPECT_TRUE(rod);
  EXPECT_EQ(accepted, 2u);
  EXPECT_GE(d.specks, 1u);
}

TEST(MarkerDetection, NothingAboveTheThresholdFindsNothing) {
  Volume ct = Volume::zeros(clinical_grid(), VoxelType::int16);
  const MarkerDetection d = detect_markers(ct, {});
  EXPECT_TRUE(d.candidates.empty());
  EXPECT_EQ(d.specks, 0u);
}

}  // namespace
}  // namespace lapnav::core::registration
