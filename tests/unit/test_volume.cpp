// The Volume type: index <-> physical conversion, geometry checks, label counts.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "lapnav/core/volume/labels.hpp"
#include "lapnav/core/volume/volume.hpp"

namespace lapnav::core {
namespace {

VolumeGeometry oblique() {
  VolumeGeometry g;
  g.size = {7, 5, 3};
  g.spacing_mm = {0.7, 0.9, 2.5};
  g.origin_mm = {-153.7, -307.7, 1200.0};  // far from the origin, as scanner tables put it
  g.direction = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  return g;
}

TEST(VolumeGeometry, FirstVoxelCentreIsTheOriginAndAxesStepBySpacingAlongTheirDirection) {
  const VolumeGeometry g = oblique();
  EXPECT_LT((g.physical(Eigen::Vector3d::Zero()) - g.origin_mm).norm(), 1e-12);
  for (int a = 0; a < 3; ++a) {
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    step[a] = 1;
    const Eigen::Vector3d d = g.physical(step) - g.origin_mm;
    EXPECT_NEAR(d.norm(), g.spacing_mm[a], 1e-12);
    EXPECT_LT((d.normalized() - g.direction.col(a)).norm(), 1e-12);
  }
}

TEST(VolumeGeometry, IndexAndPhysicalAreInversesAndAgreeWithTheMatrix) {
  const VolumeGeometry g = oblique();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-2, 8);
  for (int t = 0; t < 100; ++t) {
    const Eigen::Vector3d ijk(u(rng), u(rng), u(rng));
    const Eigen::Vector3d p = g.physical(ijk);
    EXPECT_LT((g.index(p) - ijk).norm(), 1e-9);
    EXPECT_LT(((g.index_to_physical() * ijk.homogeneous()).head<3>() - p).norm(), 1e-9);
  }
}

TEST(VolumeGeometry, ContainsTheVoxelsOwnHalfWidthAndNoMore) {
  const VolumeGeometry g = oblique();
  EXPECT_TRUE(g.contains(g.physical(Eigen::Vector3d(-0.49, 0, 0))));
  EXPECT_TRUE(g.contains(g.physical(Eigen::Vector3d(6.49, 4.49, 2.49))));
  EXPECT_FALSE(g.contains(g.physical(Eigen::Vector3d(-0.51, 0, 0))));
  EXPECT_FALSE(g.contains(g.physical(Eigen::Vector3d(0, 0, 2.51))));
}

TEST(VolumeGeometry, RefusesWhatTheOverlayCannotUse) {
  EXPECT_FALSE(oblique().invalid());
  VolumeGeometry g = oblique();
  g.size[1] = 0;
  EXPECT_NE(g.invalid()->find("no voxels"), std::string::npos);
  g = oblique();
  g.spacing_mm[2] = 0;
  EXPECT_NE(g.invalid()->find("spacing along index axis 2"), std::string::npos);
  g = oblique();
  g.spacing_mm[0] = std::nan("");
  EXPECT_TRUE(g.invalid());
  g = oblique();
  g.direction(0, 1) += 0.01;  // sheared
  EXPECT_NE(g.invalid()->find("not orthonormal"), std::string::npos);
  g = oblique();
  g.direction.col(2) *= -1;  // a left-handed index frame is still a valid geometry
  EXPECT_FALSE(g.invalid());
}

TEST(Volume, TypedAccessRefusesTheWrongType) {
  Volume v = Volume::zeros(oblique(), VoxelType::int16);
  v.voxels<std::int16_t>()[3] = -1000;
  v.voxels<std::int16_t>()[4] = 3071;
  EXPECT_EQ(v.value(3), -1000);
  EXPECT_EQ(v.range(), std::make_pair(-1000.0, 3071.0));
  EXPECT_DEATH(v.voxels<float>(), "a int16 volume read as float");  // a programming error
  EXPECT_DEATH(v.voxels<std::uint16_t>(), "a int16 volume read as uint16");
}

TEST(Labels, CountsEachPresentValue) {
  Volume v = Volume::zeros(oblique(), VoxelType::uint8);
  auto x = v.voxels<std::uint8_t>();
  x[0] = 1;
  x[1] = 1;
  x[2] = 7;
  x[104] = 255;
  const auto counts = count_labels(v);
  ASSERT_TRUE(counts);
  ASSERT_EQ(counts.value().size(), 3u);
  EXPECT_EQ(counts.value()[0].value, 1);
  EXPECT_EQ(counts.value()[0].voxels, 2u);
  EXPECT_EQ(counts.value()[1].value, 7);
  EXPECT_EQ(counts.value()[2].value, 255);
  EXPECT_EQ(counts.value()[2].voxels, 1u);
}

TEST(Labels, RefusesFloatsAndNegativeLabels) {
  EXPECT_FALSE(count_labels(Volume::zeros(oblique(), VoxelType::float32)));
  Volume v = Volume::zeros(oblique(), VoxelType::int16);
  v.voxels<std::int16_t>()[9] = -2;
  const auto counts = count_labels(v);
  ASSERT_FALSE(counts);
  EXPECT_NE(counts.error().message.find("negative value -2"), std::string::npos);
}

TEST(Labels, BoundsHoldExactlyTheChosenLabels) {
  Volume v = Volume::zeros(oblique(), VoxelType::uint16);
  const VolumeGeometry& g = v.geometry;
  auto x = v.voxels<std::uint16_t>();
  x[g.linear(2, 3, 1)] = 4;
  x[g.linear(5, 1, 2)] = 4;
  x[g.linear(0, 0, 0)] = 2;
  x[g.linear(g.size[0] - 1, g.size[1] - 1, g.size[2] - 1)] = 9;
  const std::uint16_t tumour[] = {4}, both[] = {4, 9}, absent[] = {3};
  const auto box = label_bounds(v, tumour);
  ASSERT_TRUE(box);
  EXPECT_EQ(box->first, (std::array<std::size_t, 3>{2, 1, 1}));
  EXPECT_EQ(box->last, (std::array<std::size_t, 3>{5, 3, 2}));
  EXPECT_EQ(label_bounds(v, both)->last, (std::array<std::size_t, 3>{g.size[0] - 1, g.size[1] - 1, g.size[2] - 1}));
  EXPECT_FALSE(label_bounds(v, absent));
}

VolumeGeometry ct_grid() {
  VolumeGeometry g;
  g.size = {20, 16, 12};
  g.origin_mm = {10, 20, 30};
  return g;
}

TEST(Labels, ABoxInItsOwnGridIsItself) {
  const VolumeGeometry g = oblique();
  for (const IndexBox& b :
       {IndexBox{{0, 0, 0}, {6, 4, 2}}, IndexBox{{2, 1, 1}, {5, 3, 2}}, IndexBox{{3, 3, 0}, {3, 3, 0}}}) {
    const auto in = box_in(g, b, g);
    ASSERT_TRUE(in);
    EXPECT_EQ(in->first, b.first);
    EXPECT_EQ(in->last, b.last);
  }
}

TEST(Labels, ABoxInACoarserOrFlippedGridCoversTheSameSpace) {
  const VolumeGeometry ct = ct_grid();
  VolumeGeometry half = ct;  // labels at half the CT's resolution: label voxel i spans CT 2i - 0.5 .. 2i + 1.5
  half.size = {10, 8, 6};
  half.spacing_mm = {2, 2, 2};
  half.origin_mm = ct.origin_mm + Eigen::Vector3d::Constant(0.5);
  auto in = box_in(half, {{2, 1, 0}, {4, 3, 5}}, ct);
  ASSERT_TRUE(in);
  EXPECT_EQ(in->first, (std::array<std::size_t, 3>{4, 2, 0}));
  EXPECT_EQ(in->last, (std::array<std::size_t, 3>{9, 7, 11}));
  VolumeGeometry flipped = ct;  // index i along x is the CT's 19 - i, along y 15 - j
  flipped.direction = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  flipped.origin_mm = ct.physical({19, 15, 0});
  in = box_in(flipped, {{1, 2, 0}, {3, 4, 2}}, ct);
  ASSERT_TRUE(in);
  EXPECT_EQ(in->first, (std::array<std::size_t, 3>{16, 11, 0}));
  EXPECT_EQ(in->last, (std::array<std::size_t, 3>{18, 13, 2}));
}

TEST(Labels, ABoxInAnObliqueGridHoldsTheVoxelsOfEveryPointInIt) {
  // Ground truth by brute force: the CT voxel of each point of a fine lattice over the box's
  // space (its corners included); their bounds are the box.
  const VolumeGeometry from = oblique(), to = ct_grid();
  VolumeGeometry placed = from;
  placed.origin_mm = to.physical({9, 7, 5});
  const IndexBox box{{1, 0, 0}, {5, 3, 2}};
  Eigen::Vector3d start, extent;
  for (int k = 0; k < 3; ++k) {
    const auto u = static_cast<std::size_t>(k);
    start[k] = static_cast<double>(box.first[u]) - 0.5, extent[k] = static_cast<double>(box.last[u] - box.first[u] + 1);
  }
  std::array<long, 3> lo{1000, 1000, 1000}, hi{-1000, -1000, -1000};
  constexpr double n = 24;
  for (double a = 0; a <= n; ++a)
    for (double b = 0; b <= n; ++b)
      for (double c = 0; c <= n; ++c) {
        const Eigen::Vector3d t = to.index(placed.physical(start + extent.cwiseProduct(Eigen::Vector3d(a, b, c) / n)));
        for (int k = 0; k < 3; ++k) {
          const long v = std::lround(t[k]);
          lo[static_cast<std::size_t>(k)] = std::min(lo[static_cast<std::size_t>(k)], v);
          hi[static_cast<std::size_t>(k)] = std::max(hi[static_cast<std::size_t>(k)], v);
        }
      }
  const auto in = box_in(placed, box, to);
  ASSERT_TRUE(in);
  for (std::size_t k = 0; k < 3; ++k) {
    ASSERT_TRUE(lo[k] >= 0 && hi[k] < static_cast<long>(to.size[k])) << "the box must lie inside the CT for this test";
    EXPECT_EQ(static_cast<long>(in->first[k]), lo[k]) << k;
    EXPECT_EQ(static_cast<long>(in->last[k]), hi[k]) << k;
  }
}

TEST(Labels, ABoxPartlyOutsideTheOtherGridIsClippedAndOneWhollyOutsideIsNone) {
  const VolumeGeometry ct = ct_grid();
  VolumeGeometry shifted = ct;  // label index i is the CT's i - 5 along x
  shifted.origin_mm = ct.physical({-5, 0, 0});
  auto in = box_in(shifted, {{2, 3, 4}, {7, 5, 6}}, ct);
  ASSERT_TRUE(in);
  EXPECT_EQ(in->first, (std::array<std::size_t, 3>{0, 3, 4}));
  EXPECT_EQ(in->last, (std::array<std::size_t, 3>{2, 5, 6}));
  EXPECT_FALSE(box_in(shifted, {{0, 3, 4}, {4, 5, 6}}, ct));  // CT x from -5 to -1
  shifted.origin_mm = ct.physical({0, 0, 30});
  EXPECT_FALSE(box_in(shifted, {{0, 0, 0}, {3, 3, 3}}, ct));
}

TEST(Labels, TableFindsByValue) {
  LabelTable t{{{1, "parenchyma", {200, 100, 90}, 0.3}, {4, "tumour", {250, 250, 0}, 1}}};
  ASSERT_TRUE(t.find(4));
  EXPECT_EQ(t.find(4)->name, "tumour");
  EXPECT_FALSE(t.find(2));
}

}  // namespace
}  // namespace lapnav::core
