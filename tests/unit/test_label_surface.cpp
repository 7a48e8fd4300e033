// Label surfaces (core/volume/label_surface.hpp) against analytic shapes: closed and outward, on
// the analytic sphere within a fraction of a voxel, enclosing the segmentation's volume, and still
// so after decimation to a budget.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <utility>

#include "lapnav/core/volume/label_surface.hpp"
#include "lapnav/core/volume/nearest_surface.hpp"

namespace lapnav::core {
namespace {

struct Ball {
  Volume labels;
  Eigen::Vector3d centre_mm;
  double radius_mm = 0;
  std::size_t voxels = 0;
};

// A ball of label 3 inside a block of label 1, on a grid with the given spacing and direction.
Ball ball(double radius_mm, const Eigen::Vector3d& spacing,
          const Eigen::Matrix3d& direction = Eigen::Matrix3d::Identity()) {
  VolumeGeometry g;
  for (int a = 0; a < 3; ++a)
    g.size[static_cast<std::size_t>(a)] = static_cast<std::size_t>(std::ceil(2.6 * radius_mm / spacing[a])) + 4;
  g.spacing_mm = spacing;
  g.direction = direction;
  g.origin_mm = {-120, 35, 900};  // far from the origin, as a CT's often is
  Ball b{Volume::zeros(g, VoxelType::uint8),
         g.physical((Eigen::Vector3d(static_cast<double>(g.size[0]), static_cast<double>(g.size[1]),
                                     static_cast<double>(g.size[2])) -
                     Eigen::Vector3d::Ones()) /
                        2.0 +
                    Eigen::Vector3d(0.31, -0.17, 0.23)),
         radius_mm, 0};
  auto v = b.labels.voxels<std::uint8_t>();
  for (std::size_t k = 0; k < g.size[2]; ++k)
    for (std::size_t j = 0; j < g.size[1]; ++j)
      for (std::size_t i = 0; i < g.size[0]; ++i) {
        const bool in =
            (g.physical(Eigen::Vector3d(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k))) -
             b.centre_mm)
                .norm() <= radius_mm;
        v[g.linear(i, j, k)] = in ? 3 : 1;
        b.voxels += in;
      }
  return b;
}

// How many faces use each undirected edge, and whether every directed edge is used once.
struct EdgeUse {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> faces;
  bool consistent = true;  // each directed edge once: neighbouring triangles turn the same way
};

EdgeUse edge_use(const TriangleMesh& m) {
  EdgeUse use;
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (std::size_t t = 0; t < m.indices.size(); t += 3)
    for (std::size_t c = 0; c < 3; ++c) {
      const std::uint32_t a = m.indices[t + c], b = m.indices[t + (c + 1) % 3];
      ++use.faces[std::minmax(a, b)];
      if (++directed[{a, b}] > 1) use.consistent = false;
    }
  return use;
}

bool two_manifold_closed(const TriangleMesh& m) {
  const EdgeUse use = edge_use(m);
  if (!use.consistent) return false;
  for (const auto& [edge, faces] : use.faces)
    if (faces != 2) return false;
  return true;
}

// Divergence theorem: the volume a closed, outward mesh encloses.
double enclosed_ml(const TriangleMesh& m) {
  double six_v = 0;
  for (std::size_t t = 0; t < m.indices.size(); t += 3) {
    const Eigen::Vector3d a = m.positions_mm[m.indices[t]].cast<double>();
    const Eigen::Vector3d b = m.positions_mm[m.indices[t + 1]].cast<double>();
    const Eigen::Vector3d c = m.positions_mm[m.indices[t + 2]].cast<double>();
    six_v += a.dot(b.cross(c));
  }
  return six_v / 6 / 1000;
}

struct Deviation {
  double rms = 0, max = 0;
};
Deviation from_sphere(const TriangleMesh& m, const Ball& b) {
  Deviation d;
  for (const auto& p : m.positions_mm) {
    const double e = std::abs((p.cast<double>() - b.centre_mm).norm() - b.radius_mm);
    d.rms += e * e;
    d.max = std::max(d.max, e);
  }
  d.rms = std::sqrt(d.rms / static_cast<double>(m.positions_mm.size()));
  return d;
}

// The faces' normals against the sphere's at their centroids: RMS angle in degrees.
double normal_error_deg(const TriangleMesh& m, const Ball& b) {
  double sum = 0;
  for (std::size_t t = 0; t < m.indices.size(); t += 3) {
    const Eigen::Vector3d a = m.positions_mm[m.indices[t]].cast<double>();
    const Eigen::Vector3d p = m.positions_mm[m.indices[t + 1]].cast<double>();
    const Eigen::Vector3d c = m.positions_mm[m.indices[t + 2]].cast<double>();
    const Eigen::Vector3d n = (p - a).cross(c - a).normalized();
    const double cosine = std::clamp(n.dot(((a + p + c) / 3 - b.centre_mm).normalized()), -1.0, 1.0);
    sum += std::pow(std::acos(cosine) * 180 / std::numbers::pi, 2);
  }
  return std::sqrt(sum / static_cast<double>(m.triangle_count()));
}

double sphere_ml(double r) { return 4.0 / 3.0 * std::numbers::pi * r * r * r / 1000; }

TEST(LabelSurface, BallIsAClosedOutwardSurfaceOnTheAnalyticSphere) {
  const Ball b = ball(12, {1, 1, 1});
  const auto s = label_surface(b.labels, 3);
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(s.value().mesh.triangle_count(),
            s.value().extracted_triangles);  // no budget, no decimation
  const TriangleMesh& m = s.value().mesh;
  ASSERT_TRUE(two_manifold_closed(m));
  const long euler = static_cast<long>(m.positions_mm.size()) - static_cast<long>(edge_use(m).faces.size()) +
                     static_cast<long>(m.triangle_count());
  EXPECT_EQ(euler, 2);  // one sphere
  // The segmentation is the voxels; the analytic ball is what they sample.
  EXPECT_NEAR(enclosed_ml(m), static_cast<double>(b.voxels) / 1000, 0.03 * static_cast<double>(b.voxels) / 1000);
  EXPECT_NEAR(enclosed_ml(m), sphere_ml(b.radius_mm), 0.03 * sphere_ml(b.radius_mm));
  const Deviation d = from_sphere(m, b);
  EXPECT_LT(d.rms, 0.1);  // mm, with 1 mm voxels
  EXPECT_LT(d.max, 0.5);
  for (std::size_t v = 0; v < m.positions_mm.size(); ++v)
    EXPECT_GT(m.normals[v].cast<double>().dot((m.positions_mm[v].cast<double>() - b.centre_mm).normalized()), 0.9) << v;
}

TEST(LabelSurface, SmoothingRemovesTheVoxelStaircaseWithoutShrinking) {
  // Measured on this ball (1 mm voxels), iterations: vertex RMS, face normal RMS, volume error:
  //   0: 0.144 mm, 14.4 deg, -0.5 %   16: 0.096 mm, 6.6 deg, -0.1 %
  //  32: 0.088 mm,  5.1 deg, +0.2 %   64: 0.089 mm, 4.1 deg, +0.9 %
  const Ball b = ball(12, {1, 1, 1});
  LabelSurfaceOptions raw;
  raw.smoothing_iterations = 0;
  const TriangleMesh stairs = label_surface(b.labels, 3, raw).value().mesh;
  const TriangleMesh smooth = label_surface(b.labels, 3).value().mesh;
  EXPECT_GT(normal_error_deg(stairs, b), 12);
  EXPECT_LT(normal_error_deg(smooth, b), 6);
  EXPECT_LT(from_sphere(smooth, b).rms, 0.1);
  EXPECT_NEAR(enclosed_ml(smooth), sphere_ml(b.radius_mm), 0.005 * sphere_ml(b.radius_mm));
}

TEST(LabelSurface, ObliqueAnisotropicAndMirroredGridsStayOutwardAndInMillimetres) {
  const Eigen::Matrix3d rotation = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  Eigen::Matrix3d mirrored = rotation;
  mirrored.col(0) *= -1;  // a left-handed index frame, as some scanners store
  for (const Eigen::Matrix3d& direction : {rotation, mirrored}) {
    const Ball b = ball(14, {0.7, 0.8, 2.0}, direction);
    const auto s = label_surface(b.labels, 3);
    ASSERT_TRUE(s);
    const TriangleMesh& m = s.value().mesh;
    EXPECT_TRUE(two_manifold_closed(m));
    EXPECT_NEAR(enclosed_ml(m), sphere_ml(b.radius_mm), 0.03 * sphere_ml(b.radius_mm)) << direction.determinant();
    EXPECT_LT(from_sphere(m, b).rms, 0.35);  // mm, with 2 mm slices
  }
}

TEST(LabelSurface, DecimationMeetsTheBudgetAndStaysClosedAndNearTheSurface) {
  const Ball b = ball(12, {1, 1, 1});
  const auto full = label_surface(b.labels, 3).value();
  for (const std::size_t budget : {4000u, 1000u, 300u}) {
    LabelSurfaceOptions o;
    o.triangle_budget = budget;
    const auto s = label_surface(b.labels, 3, o);
    ASSERT_TRUE(s);
    const TriangleMesh& m = s.value().mesh;
    EXPECT_EQ(s.value().extracted_triangles, full.mesh.triangle_count());
    EXPECT_LE(m.triangle_count(), budget);
    EXPECT_GT(m.triangle_count(), budget * 8 / 10);
    EXPECT_TRUE(two_manifold_closed(m)) << budget;
    EXPECT_NEAR(enclosed_ml(m), sphere_ml(b.radius_mm), 0.05 * sphere_ml(b.radius_mm)) << budget;
    // The vertices kept are original ones, moved by no more than the reported error.
    EXPECT_LT(from_sphere(m, b).max, from_sphere(full.mesh, b).max + s.value().decimation_error_mm + 1e-3) << budget;
    EXPECT_GT(s.value().decimation_error_mm, 0);
    EXPECT_LT(s.value().decimation_error_mm, 1.0);
  }
}

TEST(LabelSurface, LabelAtTheVolumeBorderAndRandomBlobsAreClosed) {
  VolumeGeometry g;
  g.size = {14, 12, 10};
  Volume v = Volume::zeros(g, VoxelType::uint16);
  std::mt19937 rng(5);
  std::bernoulli_distribution in(0.45);
  for (auto& x : v.voxels<std::uint16_t>()) x = in(rng) ? 700 : 2;  // every border voxel's face included
  const auto s = label_surface(v, 700);
  ASSERT_TRUE(s);
  const EdgeUse use = edge_use(s.value().mesh);
  for (const auto& [edge, faces] : use.faces) ASSERT_EQ(faces % 2, 0);  // closed, checkerboards shared by four
  // Each voxel face between inside and outside is one quad: two triangles.
  std::size_t faces = 0;
  const auto x = v.voxels<std::uint16_t>();
  auto inside = [&](long i, long j, long k) {
    return i >= 0 && j >= 0 && k >= 0 && i < 14 && j < 12 && k < 10 &&
           x[g.linear(static_cast<std::size_t>(i), static_cast<std::size_t>(j), static_cast<std::size_t>(k))] == 700;
  };
  for (long k = -1; k < 10; ++k)
    for (long j = -1; j < 12; ++j)
      for (long i = -1; i < 14; ++i)
        faces += (inside(i, j, k) != inside(i + 1, j, k)) + (inside(i, j, k) != inside(i, j + 1, k)) +
                 (inside(i, j, k) != inside(i, j, k + 1));
  EXPECT_EQ(s.value().mesh.triangle_count(), 2 * faces);
  for (const auto& n : s.value().mesh.normals) EXPECT_TRUE(n.allFinite());
}

TEST(LabelSurface, RefusesWhatHasNoSurface) {
  const Ball b = ball(4, {1, 1, 1});
  const auto absent = label_surface(b.labels, 9);
  ASSERT_FALSE(absent);
  EXPECT_EQ(absent.error().message, "no voxel has label 9, so it has no surface");
  VolumeGeometry g;
  g.size = {2, 2, 2};
  EXPECT_FALSE(label_surface(Volume::zeros(g, VoxelType::float32), 1));
  LabelSurfaceOptions bad;
  bad.smoothing_iterations = -1;
  EXPECT_FALSE(label_surface(b.labels, 3, bad));
}

TEST(NearestSurface, ClosestPointOnATriangleInEachRegion) {
  const Eigen::Vector3d a(0, 0, 0), b(4, 0, 0), c(0, 3, 0);
  auto closest = [&](const Eigen::Vector3d& p) { return closest_point_on_triangle(p, a, b, c); };
  EXPECT_TRUE(closest({1, 1, 5}).isApprox(Eigen::Vector3d(1, 1, 0)));  // above the face
  EXPECT_TRUE(closest({-2, -1, 1}).isApprox(a));                       // beyond a vertex
  EXPECT_TRUE(closest({6, -1, 0}).isApprox(b));
  EXPECT_TRUE(closest({-1, 5, 2}).isApprox(c));
  EXPECT_TRUE(closest({2, -3, 1}).isApprox(Eigen::Vector3d(2, 0, 0)));       // beside edge ab
  EXPECT_TRUE(closest({-3, 1.5, 0}).isApprox(Eigen::Vector3d(0, 1.5, 0)));   // beside edge ac
  EXPECT_TRUE(closest({4, 3, 0}).isApprox(Eigen::Vector3d(2.56, 1.08, 0)));  // beside edge bc: (4,3) onto 3x + 4y = 12
  const Eigen::Vector3d on_line = closest_point_on_triangle({5, 1, 0}, a, b, Eigen::Vector3d(2, 0, 0));  // zero area
  EXPECT_TRUE(on_line.isApprox(b)) << on_line.transpose();
}

TEST(NearestSurface, DistanceToABallsSurfaceIsTheAnalyticOne) {
  const Ball b = ball(12, {0.8, 0.8, 1.6});
  const auto s = label_surface(b.labels, 3).value();
  // The mesh is off the sphere by up to this much (thick slices leave more of a staircase at the
  // poles); a distance to the mesh can be off the analytic one by no more.
  const double off = from_sphere(s.mesh, b).max + 0.02;
  EXPECT_LT(off, 0.7);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 40; ++i) {
    const Eigen::Vector3d p = b.centre_mm + 20 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    const auto q = nearest_surface_point(s.mesh, p);
    ASSERT_TRUE(q);
    EXPECT_NEAR(q->distance_mm, std::abs((p - b.centre_mm).norm() - b.radius_mm), off) << p.transpose();
    EXPECT_NEAR(q->distance_mm, (q->point_mm - p).norm(), 1e-9);
    EXPECT_NEAR((q->point_mm - b.centre_mm).norm(), b.radius_mm, off);
  }
  EXPECT_FALSE(nearest_surface_point(TriangleMesh{}, b.centre_mm));
}

}  // namespace
}  // namespace lapnav::core
