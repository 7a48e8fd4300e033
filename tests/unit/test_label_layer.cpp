// The label layer (render/label_layer.hpp) on analytic spheres: the silhouette where the sphere
// projects, the opacity of two faces exact, the colour the label's, any draw order the same
// image, nearer surfaces weighing more, and the GL objects it made released with it.
#include "lapnav/render/label_layer.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "gl_fixture.hpp"
#include "lapnav/render/render_target.hpp"

namespace lapnav::render {
namespace {

// A UV sphere, outward normals; its chords stay within R (1 - cos(pi / 64)) = 0.0012 R of it.
core::TriangleMesh sphere(const Eigen::Vector3f& centre, float radius) {
  core::TriangleMesh m;
  const int rings = 64, segments = 128;
  for (int r = 0; r <= rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const double theta = std::numbers::pi * r / rings, phi = 2 * std::numbers::pi * s / segments;
      const Eigen::Vector3f n(static_cast<float>(std::sin(theta) * std::cos(phi)),
                              static_cast<float>(std::sin(theta) * std::sin(phi)), static_cast<float>(std::cos(theta)));
      m.positions_mm.push_back(centre + radius * n);
      m.normals.push_back(n);
    }
  auto at = [&](int r, int s) { return static_cast<std::uint32_t>(r * segments + (s % segments)); };
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s)
      for (const std::uint32_t i : {at(r, s), at(r + 1, s), at(r + 1, s + 1), at(r, s), at(r + 1, s + 1), at(r, s + 1)})
        m.indices.push_back(i);
  return m;
}

struct View {
  core::CameraModel camera;
  core::Pose T_camera_ct;
};

// A 160 x 120 camera looking down the CT's oblique axis, the point `target` 120 mm ahead.
View view(const Eigen::Vector3d& target) {
  View v;
  v.camera.width = 160, v.camera.height = 120, v.camera.fx = 210, v.camera.fy = 205, v.camera.cx = 81.2,
  v.camera.cy = 58.7;
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.9, Eigen::Vector3d(1, -0.4, 0.3).normalized()));
  v.T_camera_ct = {q, Eigen::Vector3d(0, 0, 120) - q * target};
  return v;
}

std::vector<float> render(const LabelLayer& layer, const View& v, std::span<const std::size_t> order = {}) {
  auto target = RenderTarget::create(v.camera.width, v.camera.height, ColourFormat::rgba32f);
  EXPECT_TRUE(target);
  target.value().bind();
  glClearColor(0, 0, 0, 0);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  order.empty() ? layer.draw(v.camera, v.T_camera_ct) : layer.draw(v.camera, v.T_camera_ct, order);
  return target.value().read_rgba32f();
}

// The distance from `centre` to pixel (u, v)'s ray.
double miss_distance(const View& v, const Eigen::Vector3d& centre, double u, double w) {
  const Eigen::Vector2d xy = v.camera.from_pixel({u, w});
  const core::Pose T_ct_camera = v.T_camera_ct.inverse();
  const Eigen::Vector3d d = (T_ct_camera.rotation * Eigen::Vector3d(xy.x(), xy.y(), 1)).normalized();
  const Eigen::Vector3d to_centre = centre - T_ct_camera.translation_mm;
  return (to_centre - to_centre.dot(d) * d).norm();
}

class LabelLayerTest : public GlTest {};

const Eigen::Vector3d centre(-40, 210, -1150);  // CT coordinates far from the origin

TEST_F(LabelLayerTest, SphereCoversItsSilhouetteWithTheOpacityOfTwoFaces) {
  const float radius = 12, opacity = 0.4f;
  const Eigen::Vector3f colour(0.9f, 0.3f, 0.1f);
  const std::vector<LabelMesh> meshes{{sphere(centre.cast<float>(), radius), colour, opacity}};
  const auto layer = LabelLayer::create(meshes, 160, 120);
  ASSERT_TRUE(layer) << layer.error().message;
  const View v = view(centre);
  const std::vector<float> image = render(layer.value(), v);
  const double two_faces = 1 - (1 - opacity) * (1 - opacity);
  const double mm_per_pixel = 120.0 / 210;
  int inside = 0;
  for (std::uint32_t y = 0; y < 120; ++y)
    for (std::uint32_t x = 0; x < 160; ++x) {
      const float* p = &image[4 * (y * 160 + x)];
      const double miss = miss_distance(v, centre, x, y);
      if (miss < radius - mm_per_pixel) {
        ++inside;
        ASSERT_NEAR(p[3], two_faces, 2e-3) << x << "," << y;
      } else if (miss > radius + mm_per_pixel) {
        ASSERT_EQ(p[3], 0) << x << "," << y;
        ASSERT_EQ(p[0], 0) << x << "," << y;
      }
    }
  EXPECT_GT(inside, 1000);
  // At the centre both faces face the camera: Phong's headlight at full strength,
  // c (0.2 + 0.6) + 0.2, premultiplied.
  const Eigen::Vector2d c =
      v.camera.to_pixel((v.T_camera_ct.apply(centre) / v.T_camera_ct.apply(centre).z()).head<2>());
  const float* p =
      &image[4 * (static_cast<std::size_t>(std::lround(c.y())) * 160 + static_cast<std::size_t>(std::lround(c.x())))];
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(p[k], (0.8 * colour[k] + 0.2) * two_faces, 0.01 * two_faces) << k;
}

TEST_F(LabelLayerTest, AnyDrawOrderGivesTheSameImage) {
  const std::vector<LabelMesh> meshes{
      {sphere(centre.cast<float>(), 12), {0.9f, 0.2f, 0.2f}, 0.5f},
      {sphere((centre + Eigen::Vector3d(6, -3, 4)).cast<float>(), 8), {0.2f, 0.3f, 0.9f}, 0.7f},
      {sphere((centre + Eigen::Vector3d(-5, 4, -6)).cast<float>(), 6), {0.9f, 0.9f, 0.1f}, 0.9f},
  };
  const auto layer = LabelLayer::create(meshes, 160, 120);
  ASSERT_TRUE(layer);
  const View v = view(centre);
  const std::vector<std::size_t> forward{0, 1, 2}, backward{2, 1, 0}, mixed{1, 2, 0};
  const std::vector<float> a = render(layer.value(), v, forward);
  int covered = 0;
  for (std::size_t i = 3; i < a.size(); i += 4) covered += a[i] > 0;
  EXPECT_GT(covered, 1000);
  for (const auto* order : {&backward, &mixed}) {
    const std::vector<float> b = render(layer.value(), v, *order);
    double worst = 0;
    for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, static_cast<double>(std::abs(a[i] - b[i])));
    EXPECT_LT(worst, 2e-3);  // half-float sums added in another order
  }
}

TEST_F(LabelLayerTest, TheNearerSurfaceColoursMore) {
  // A red sphere in front of a blue one, equally opaque: where they overlap, red dominates.
  const View v = view(centre);
  const Eigen::Vector3d towards_camera = v.T_camera_ct.inverse().rotation * Eigen::Vector3d(0, 0, -1);
  const std::vector<LabelMesh> meshes{
      {sphere((centre + 30 * towards_camera).cast<float>(), 4), {1, 0, 0}, 0.5f},
      {sphere((centre - 30 * towards_camera).cast<float>(), 8), {0, 0, 1}, 0.5f},
  };
  const auto layer = LabelLayer::create(meshes, 160, 120);
  ASSERT_TRUE(layer);
  const std::vector<float> image = render(layer.value(), v);
  const Eigen::Vector2d c =
      v.camera.to_pixel((v.T_camera_ct.apply(centre) / v.T_camera_ct.apply(centre).z()).head<2>());
  const float* p =
      &image[4 * (static_cast<std::size_t>(std::lround(c.y())) * 160 + static_cast<std::size_t>(std::lround(c.x())))];
  EXPECT_NEAR(p[3], 1 - std::pow(0.5, 4), 2e-3);  // four faces
  EXPECT_GT(p[0], 1.5 * p[2]);
}

TEST_F(LabelLayerTest, MakesItsObjectsAndReleasesThem) {
  const int buffers = live_objects(GlKind::buffer), textures = live_objects(GlKind::texture_2d),
            programs = live_objects(GlKind::program), framebuffers = live_objects(GlKind::framebuffer);
  {
    const std::vector<LabelMesh> meshes{{sphere(centre.cast<float>(), 5), {1, 1, 1}, 1},
                                        {sphere(centre.cast<float>(), 3), {1, 1, 1}, 1}};
    const auto layer = LabelLayer::create(meshes, 64, 48);
    ASSERT_TRUE(layer);
    EXPECT_EQ(layer.value().triangle_count(), 2u * 64 * 128 * 2);
    EXPECT_EQ(live_objects(GlKind::buffer) - buffers, 4);  // vertices and indices per mesh
    EXPECT_EQ(live_objects(GlKind::texture_2d) - textures, 2);
    EXPECT_EQ(live_objects(GlKind::framebuffer) - framebuffers, 1);
    EXPECT_EQ(live_objects(GlKind::program) - programs, 2);
    EXPECT_EQ(live_objects(GlKind::texture_3d), 0);
  }
  EXPECT_EQ(live_objects(GlKind::buffer), buffers);
  EXPECT_EQ(live_objects(GlKind::texture_2d), textures);
  EXPECT_EQ(live_objects(GlKind::program), programs);
}

TEST_F(LabelLayerTest, RefusesBrokenMeshesAndStyles) {
  core::TriangleMesh m = sphere(centre.cast<float>(), 5);
  auto refused = [](const LabelMesh& mesh) {
    const auto layer = LabelLayer::create(std::vector<LabelMesh>{mesh}, 64, 48);
    return layer ? std::string() : layer.error().message;
  };
  EXPECT_EQ(refused({m, {1, 1, 1}, 1.5f}), "label layer: mesh 0: colour and opacity must be in 0..1");
  LabelMesh beyond{m, {1, 1, 1}, 1};
  beyond.mesh.indices.back() = static_cast<std::uint32_t>(m.positions_mm.size());
  EXPECT_EQ(refused(beyond), "label layer: mesh 0 has an index beyond its vertices");
  LabelMesh nan{m, {1, 1, 1}, 1};
  nan.mesh.positions_mm[7].x() = std::nanf("");
  EXPECT_EQ(refused(nan), "label layer: mesh 0 has a non-finite vertex");
  LabelMesh unnormalled{m, {1, 1, 1}, 1};
  unnormalled.mesh.normals.pop_back();
  EXPECT_EQ(refused(unnormalled), "label layer: mesh 0 needs one normal per vertex and three indices per triangle");
  EXPECT_FALSE(LabelLayer::create(std::vector<LabelMesh>{}, 0, 48));
}

}  // namespace
}  // namespace lapnav::render
