// Volume ray casting against analytic volumes: a ball of density
// rho(r) = rho0 (1 - r^2 / R^2) in an oblique, anisotropic grid far from the origin. With a
// linear transfer function sigma = k value, the ray that passes b from the centre has optical
// depth  k rho0 (4/3) (R^2 - b^2)^(3/2) / R^2,  so its opacity is 1 - exp(-that); its maximum
// is rho0 (1 - b^2 / R^2). Every pixel's rendered opacity (and maximum) is checked. A cone
// rho0 (1 - r / R0) has spheres for isosurfaces: every hit must lie on one, shaded by its normal.
#include <gtest/gtest.h>
#include <linux/videodev2.h>

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <random>

#include "gl_fixture.hpp"
#include "lapnav/render/empty_space.hpp"
#include "lapnav/render/render_target.hpp"
#include "lapnav/render/sliced_volume_layer.hpp"
#include "lapnav/render/video_layer.hpp"
#include "lapnav/render/volume_layer.hpp"

namespace lapnav::render {
namespace {

using VolumeRendering = GlTest;

constexpr double rho0 = 1000, radius = 20, k = 2.0 / (rho0 * 4.0 / 3.0 * radius);  // optical depth 2 through the centre

struct Ball {
  core::Volume volume;
  Eigen::Vector3d centre_mm;
};

// The ball of the file's header; `cone`: rho0 (1 - r / cone_radius) instead, whose iso value
// rho0 (1 - radius / cone_radius) is a sphere of `radius`.
constexpr double cone_radius = 24;

Ball ball(bool cone = false) {
  core::VolumeGeometry g;
  g.size = {60, 56, 32};
  g.spacing_mm = {0.8, 0.9, 1.5};
  g.origin_mm = {-140, -260, 900};
  g.direction = Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, 1, 0.3).normalized()).toRotationMatrix();
  Ball b{core::Volume::zeros(g, core::VoxelType::float32), g.physical(Eigen::Vector3d(29.5, 27.5, 15.5))};
  auto v = b.volume.voxels<float>();
  for (std::size_t kk = 0; kk < g.size[2]; ++kk)
    for (std::size_t j = 0; j < g.size[1]; ++j)
      for (std::size_t i = 0; i < g.size[0]; ++i) {
        const Eigen::Vector3d ijk(static_cast<double>(i), static_cast<double>(j), static_cast<double>(kk));
        const double r = (g.physical(ijk) - b.centre_mm).norm();
        v[g.linear(i, j, kk)] =
            static_cast<float>(rho0 * std::max(0.0, cone ? 1 - r / cone_radius : 1 - r * r / (radius * radius)));
      }
  return b;
}

// White, sigma = k value, over 0 .. rho0.
TransferFunction linear_transfer() {
  TransferFunction t;
  t.low = 0;
  t.high = rho0;
  for (int i = 0; i < 64; ++i) {
    const float x = static_cast<float>(i) / 63.0f;
    t.colour_sigma.emplace_back(x, x, x, static_cast<float>(k * rho0) * x);
  }
  return t;
}

struct View {
  core::CameraModel camera;
  core::Pose T_camera_ct;
};

// A 200 x 160 camera 150 mm from the ball's centre, looking at it.
View view(const Ball& b) {
  View v;
  v.camera.width = 200, v.camera.height = 160, v.camera.fx = 260, v.camera.fy = 255, v.camera.cx = 101.3,
  v.camera.cy = 78.6;
  const Eigen::Quaterniond q(Eigen::AngleAxisd(-2.3, Eigen::Vector3d(0.2, 1, -0.5).normalized()));
  v.T_camera_ct = {q, Eigen::Vector3d(1.5, -2, 150) - q * b.centre_mm};
  return v;
}

// What `draw` draws into a cleared float target of the view's size.
std::vector<float> render_with(const View& v, const std::function<void()>& draw) {
  auto target = RenderTarget::create(v.camera.width, v.camera.height, ColourFormat::rgba32f);
  EXPECT_TRUE(target);
  target.value().bind();
  glClearColor(0, 0, 0, 0);
  glClear(GL_COLOR_BUFFER_BIT);
  draw();
  return target.value().read_rgba32f();
}

// The layer's float image, or (`hit_positions`) the isosurface points it hits.
std::vector<float> render(const VolumeLayer& layer, const View& v, bool hit_positions = false) {
  return render_with(v, [&] {
    hit_positions ? layer.draw_hit_positions(v.camera, v.T_camera_ct) : layer.draw(v.camera, v.T_camera_ct);
  });
}

// Pixel (u, v)'s ray's direction in CT.
Eigen::Vector3d ray_direction(const View& v, double u, double w) {
  const Eigen::Vector2d xy = v.camera.from_pixel({u, w});
  return (v.T_camera_ct.inverse().rotation * Eigen::Vector3d(xy.x(), xy.y(), 1)).normalized();
}

// The distance from the ball's centre to pixel (u, v)'s ray.
double miss_distance(const View& v, const Ball& b, double u, double w) {
  const Eigen::Vector3d d = ray_direction(v, u, w);
  const Eigen::Vector3d to_centre = b.centre_mm - v.T_camera_ct.inverse().translation_mm;
  return (to_centre - to_centre.dot(d) * d).norm();
}

TEST_F(VolumeRendering, OpacityAlongEachRayIsTheIntegral) {
  const Ball b = ball();
  const View v = view(b);
  auto layer = VolumeLayer::create(b.volume, linear_transfer(), {Compositing::emission_absorption, 0.25, 1.0});
  ASSERT_TRUE(layer) << layer.error().message;
  const auto rgba = render(layer.value(), v);
  double worst = 0, worst_rim = 0;
  int inside = 0;
  for (std::uint32_t w = 0; w < v.camera.height; ++w)
    for (std::uint32_t u = 0; u < v.camera.width; ++u) {
      const double miss = miss_distance(v, b, u, w);
      const double depth =
          miss < radius ? k * rho0 * 4.0 / 3.0 * std::pow(radius * radius - miss * miss, 1.5) / (radius * radius) : 0;
      const double expected = 1 - std::exp(-depth);
      const double e = std::abs(rgba[(std::size_t{w} * v.camera.width + u) * 4 + 3] - expected);
      // Within a voxel (1.5 mm) of the rim, the sampled field is not the continuous ball: the
      // interpolation across its edge adds up to 0.03 there.
      (miss < radius - 1.5 ? worst : worst_rim) = std::max(miss < radius - 1.5 ? worst : worst_rim, e);
      inside += miss < radius;
    }
  std::printf(
      "emission-absorption opacity against the integral: worst %.5f over %d rays through the ball (%.5f at its rim)\n",
      worst, inside, worst_rim);
  EXPECT_GT(inside, 3000);
  EXPECT_LT(worst, 0.01);  // one per cent of opacity
  EXPECT_LT(worst_rim, 0.03);
}

TEST_F(VolumeRendering, TheThesisSlicingGivesTheIntegralToo) {
  // 2D multi-texturing (sec. 3.4): the same ball and view, slices across the axis nearest the
  // view, with 0, 1 and 3 interpolated slices between stored ones (eq. 3.1). The ball's smooth
  // density is integrated well by any of them (0.0064 worst for each); thin structures are
  // where the intermediate slices count (bench_volume_render).
  const Ball b = ball();
  const View v = view(b);
  for (const int m : {1, 2, 4}) {
    auto layer = SlicedVolumeLayer::create(b.volume, linear_transfer(), m);
    ASSERT_TRUE(layer) << layer.error().message;
    const auto rgba = render_with(v, [&] { layer.value().draw(v.camera, v.T_camera_ct); });
    double worst = 0;
    for (std::uint32_t w = 0; w < v.camera.height; ++w)
      for (std::uint32_t u = 0; u < v.camera.width; ++u) {
        const double miss = miss_distance(v, b, u, w);
        if (miss > radius - 1.5) continue;  // the rim, as above
        const double expected =
            1 - std::exp(-k * rho0 * 4.0 / 3.0 * std::pow(radius * radius - miss * miss, 1.5) / (radius * radius));
        worst = std::max(worst, std::abs(rgba[(std::size_t{w} * v.camera.width + u) * 4 + 3] - expected));
      }
    std::printf("2D slicing, %d slice(s) per voxel: opacity against the integral, worst %.5f\n", m, worst);
    EXPECT_LT(worst, 0.01) << m;  // as the ray caster's
  }
  // The stack follows the view: looking along each index axis picks that axis.
  const auto layer = SlicedVolumeLayer::create(b.volume, linear_transfer());
  ASSERT_TRUE(layer);
  for (int a = 0; a < 3; ++a) {
    const Eigen::Vector3d axis = b.volume.geometry.direction.col(a);
    const Eigen::Quaterniond look =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis);  // camera z along the axis
    const core::Pose T_ct_camera{look, b.centre_mm - 150 * axis};
    EXPECT_EQ(layer.value().axis_for(T_ct_camera.inverse()), a);
  }
  EXPECT_FALSE(SlicedVolumeLayer::create(b.volume, linear_transfer(), 0));
}

TEST_F(VolumeRendering, MaximumIntensityIsTheRaysPeak) {
  const Ball b = ball();
  const View v = view(b);
  auto layer = VolumeLayer::create(b.volume, linear_transfer(), {Compositing::maximum_intensity, 0.25, 1.0});
  ASSERT_TRUE(layer) << layer.error().message;
  const auto rgba = render(layer.value(), v);
  double worst = 0;
  for (std::uint32_t w = 0; w < v.camera.height; ++w)
    for (std::uint32_t u = 0; u < v.camera.width; ++u) {
      const double miss = miss_distance(v, b, u, w);
      if (miss > radius - 1) continue;  // the rim, where the peak is a sliver
      worst = std::max(
          worst, std::abs(rgba[(std::size_t{w} * v.camera.width + u) * 4] - (1 - miss * miss / (radius * radius))));
    }
  std::printf("maximum intensity against the peak: worst %.5f (of 1)\n", worst);
  EXPECT_LT(worst, 0.01);
}

// White everywhere, opaque from the iso value up.
TransferFunction white() {
  TransferFunction t;
  t.low = 0;
  t.high = rho0;
  for (int i = 0; i < 2; ++i) t.colour_sigma.emplace_back(1, 1, 1, 1);
  return t;
}

TEST_F(VolumeRendering, IsosurfaceLiesOnTheAnalyticSphereWithinAFractionOfAVoxel) {
  const Ball b = ball(true);
  const View v = view(b);
  VolumeLayerOptions options{Compositing::isosurface, 0.5, 0.99, rho0 * (1 - radius / cone_radius)};
  auto layer = VolumeLayer::create(b.volume, white(), options);
  ASSERT_TRUE(layer) << layer.error().message;
  const auto hits = render(layer.value(), v, true);
  double worst = 0, sum2 = 0;
  int n = 0;
  for (std::uint32_t w = 0; w < v.camera.height; ++w)
    for (std::uint32_t u = 0; u < v.camera.width; ++u) {
      const float* p = &hits[(std::size_t{w} * v.camera.width + u) * 4];
      const double miss = miss_distance(v, b, u, w);
      if (miss < radius - 0.5) {
        EXPECT_EQ(p[3], 1.0f) << "the ray " << miss << " mm from the centre misses";
      }
      if (miss > radius + 0.5) {
        EXPECT_EQ(p[3], 0.0f) << "the ray " << miss << " mm from the centre hits";
      }
      if (p[3] != 1.0f) continue;
      const double e = std::abs((Eigen::Vector3d(p[0], p[1], p[2]) - b.centre_mm).norm() - radius);
      worst = std::max(worst, e);
      sum2 += e * e;
      ++n;
    }
  std::printf(
      "isosurface against the analytic sphere: RMS %.4f mm, worst %.4f mm over %d hits (voxels 0.8 x 0.9 x 1.5 mm)\n",
      std::sqrt(sum2 / n), worst, n);
  EXPECT_GT(n, 3000);
  EXPECT_LT(worst, 0.05);  // a thirtieth of the thickest voxel
}

TEST_F(VolumeRendering, IsosurfaceShadingFollowsTheSurfaceNormal) {
  const Ball b = ball(true);
  const View v = view(b);
  VolumeLayerOptions options{Compositing::isosurface, 0.5, 0.99, rho0 * (1 - radius / cone_radius)};
  auto layer = VolumeLayer::create(b.volume, white(), options);
  ASSERT_TRUE(layer);
  const auto hits = render(layer.value(), v, true);
  const auto shaded = render(layer.value(), v);
  const core::Pose T_ct_camera = v.T_camera_ct.inverse();
  double worst = 0;
  for (std::uint32_t w = 0; w < v.camera.height; ++w)
    for (std::uint32_t u = 0; u < v.camera.width; ++u) {
      const std::size_t i = (std::size_t{w} * v.camera.width + u) * 4;
      if (hits[i + 3] != 1.0f) continue;
      const Eigen::Vector3d hit(hits[i], hits[i + 1], hits[i + 2]);
      const Eigen::Vector3d normal = (hit - b.centre_mm).normalized(),
                            towards_camera = (T_ct_camera.translation_mm - hit).normalized();
      const double d = std::abs(normal.dot(towards_camera));  // Phong with a headlight, white
      worst = std::max(worst, std::abs(shaded[i] - (0.2 + 0.6 * d + 0.2 * std::pow(d, 20))));
    }
  std::printf("isosurface shading against the analytic normal: worst %.4f (of 1)\n", worst);
  EXPECT_LT(worst, 0.02);
}

// Emission-absorption with shading: each sample white, lit by the headlight through the
// ball's radial gradient, so the ray that passes b from the centre gathers
//   C = integral of T(t) sigma(t) (0.2 + 0.6 d + 0.2 d^20) dt,  d = |(p(t) - centre) . ray| / r,
// integrated here finely on the continuous ball.
TEST_F(VolumeRendering, EmissionAbsorptionShadingLightsEachSampleByTheGradient) {
  const Ball b = ball();
  const View v = view(b);
  TransferFunction white_linear = linear_transfer();
  for (Eigen::Vector4f& e : white_linear.colour_sigma) e.head<3>().setOnes();
  VolumeLayerOptions options{Compositing::emission_absorption, 0.25, 1.0};
  options.shading = true;
  auto layer = VolumeLayer::create(b.volume, white_linear, options);
  ASSERT_TRUE(layer) << layer.error().message;
  const auto rgba = render(layer.value(), v);
  const core::Pose T_ct_camera = v.T_camera_ct.inverse();
  double worst = 0, darkest = 1;
  int inside = 0;
  for (std::uint32_t w = 0; w < v.camera.height; ++w)
    for (std::uint32_t u = 0; u < v.camera.width; ++u) {
      const double miss = miss_distance(v, b, u, w);
      if (miss > radius - 1.5) continue;  // the rim, as the opacity's test
      const Eigen::Vector3d d = ray_direction(v, u, w);
      const double along = (b.centre_mm - T_ct_camera.translation_mm).dot(d);
      const double half = std::sqrt(radius * radius - miss * miss), dt = 0.01;
      double transmittance = 1, expected = 0;
      for (double t = along - half + dt / 2; t < along + half; t += dt) {
        const Eigen::Vector3d from_centre = T_ct_camera.translation_mm + t * d - b.centre_mm;
        const double r = from_centre.norm(), sigma = k * rho0 * (1 - r * r / (radius * radius));
        const double cosine = r > 0 ? std::abs(from_centre.dot(d)) / r : 1;
        expected += transmittance * sigma * dt * (0.2 + 0.6 * cosine + 0.2 * std::pow(cosine, 20));
        transmittance *= std::exp(-sigma * dt);
      }
      const float* p = &rgba[(std::size_t{w} * v.camera.width + u) * 4];
      worst = std::max(worst, std::abs(p[0] - expected));
      darkest = std::min(darkest,
                         static_cast<double>(p[0] / p[3]));  // the light's mean over the ray, as the opacity weighs it
      ++inside;
    }
  std::printf(
      "emission-absorption shading against the integral: worst %.5f over %d rays; the least lit ray %.3f of its "
      "opacity\n",
      worst, inside, darkest);
  EXPECT_GT(inside, 3000);
  EXPECT_LT(worst, 0.01);
  EXPECT_LT(darkest, 0.8);  // unshaded, every ray's colour is its opacity
}

TEST_F(VolumeRendering, EarlyTerminationStopsAtItsOpacity) {
  const Ball b = ball();
  const View v = view(b);
  auto layer = VolumeLayer::create(b.volume, linear_transfer(), {Compositing::emission_absorption, 0.25, 0.5});
  ASSERT_TRUE(layer);
  const auto rgba = render(layer.value(), v);
  float most = 0;
  for (std::size_t i = 0; i < rgba.size(); i += 4) most = std::max(most, rgba[i + 3]);
  EXPECT_GE(most, 0.5f);
  EXPECT_LT(most, 0.52f);  // one 0.25 mm step past 0.5 at most
}

double largest_difference(const std::vector<float>& a, const std::vector<float>& b) {
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, static_cast<double>(std::abs(a[i] - b[i])));
  return worst;
}

TEST_F(VolumeRendering, EmptySpaceSkippingChangesNoPixel) {
  const Ball b = ball();
  const View v = view(b);
  TransferFunction core_only = linear_transfer();  // clear below half the peak: most blocks are
  for (std::size_t e = 0; e < core_only.colour_sigma.size() / 2; ++e) core_only.colour_sigma[e][3] = 0;
  VolumeLayerOptions none;
  none.block_mm = 0;
  none.shading = true;
  const std::vector<float> reference = render(VolumeLayer::create(b.volume, core_only, none).value(), v);
  std::size_t drawn = 0;
  for (std::size_t i = 3; i < reference.size(); i += 4) drawn += reference[i] > 0.01f;
  EXPECT_GT(drawn, 1000u);
  for (const double block : {0.5, 1.5, 2.4, 6.4, 12.8, 51.2}) {  // 1 .. the grid's voxels a side, 2 x 2 x 1 among them
    VolumeLayerOptions o = none;
    o.block_mm = block;
    EXPECT_LT(largest_difference(render(VolumeLayer::create(b.volume, core_only, o).value(), v), reference), 1e-5)
        << block;
  }
}

// Small balls strewn through the ball's grid, each of `radius_mm`, so that a ray passes many
// clear blocks, some beside a ball, between one ball and the next.
core::Volume strewn_balls(double radius_mm) {
  core::Volume volume = ball().volume;
  const core::VolumeGeometry& g = volume.geometry;
  auto v = volume.voxels<float>();
  std::fill(v.begin(), v.end(), 0.0f);
  std::mt19937 random(7);
  std::uniform_real_distribution<double> along(0, 1);
  for (int n = 0; n < 14; ++n) {
    const Eigen::Vector3d centre =
        g.physical(Eigen::Vector3d(along(random) * 59, along(random) * 55, along(random) * 31));
    for (std::size_t kk = 0; kk < g.size[2]; ++kk)
      for (std::size_t j = 0; j < g.size[1]; ++j)
        for (std::size_t i = 0; i < g.size[0]; ++i) {
          const double r =
              (g.physical(Eigen::Vector3d(static_cast<double>(i), static_cast<double>(j), static_cast<double>(kk))) -
               centre)
                  .norm();
          float& x = v[g.linear(i, j, kk)];
          x = std::max(x, static_cast<float>(rho0 * std::max(0.0, 1 - r * r / (radius_mm * radius_mm))));
        }
  }
  return volume;
}

// Leaping a block's distance onwards along the ray's octant skips only what is clear: from
// cameras on all eight diagonals of the grid (rays in every octant), each block size draws the
// image of no skipping.
TEST_F(VolumeRendering, EmptySpaceLeapingChangesNoPixelFromAnyDirection) {
  const core::Volume volume = strewn_balls(4);
  const Eigen::Vector3d centre = volume.geometry.physical(Eigen::Vector3d(29.5, 27.5, 15.5));
  const auto made = [&](double block) {
    VolumeLayerOptions o;
    o.block_mm = block;
    auto l = VolumeLayer::create(volume, linear_transfer(), o);
    EXPECT_TRUE(l);
    return std::move(l.value());
  };
  const VolumeLayer reference_layer = made(0);
  std::vector<VolumeLayer> leaping;
  for (const double block : {0.8, 1.5, 4.0}) leaping.push_back(made(block));  // 1 x 1 x 1, 2 x 2 x 1, 5 x 4 x 3 voxels
  for (unsigned octant = 0; octant < 8; ++octant) {
    // Looking along the grid's axes' octant from 120 mm back.
    const Eigen::Vector3d axes((octant & 1) ? 1 : -1, (octant & 2) ? 1 : -1, (octant & 4) ? 1 : -1);
    const Eigen::Vector3d forward = (volume.geometry.direction * axes).normalized();
    View v = view(Ball{volume, centre});
    const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(forward, Eigen::Vector3d::UnitZ());
    v.T_camera_ct = {q, -(q * (centre - 120 * forward))};
    const std::vector<float> reference = render(reference_layer, v);
    std::size_t drawn = 0;
    for (std::size_t i = 3; i < reference.size(); i += 4) drawn += reference[i] > 0.01f;
    EXPECT_GT(drawn, 2000u) << octant;
    for (const VolumeLayer& layer : leaping)
      EXPECT_LT(largest_difference(render(layer, v), reference), 1e-5) << "octant " << octant;
  }
}

TEST_F(VolumeRendering, ClipBoxDrawsOnlyItsVoxels) {
  const Ball b = ball();
  const View v = view(b);
  const auto& size = b.volume.geometry.size;
  const auto drawn = [&](const VolumeLayerOptions& o, const core::Volume& volume = {}) {
    return render(VolumeLayer::create(volume.data.empty() ? b.volume : volume, linear_transfer(), o).value(), v);
  };
  const std::vector<float> whole = drawn({});
  VolumeLayerOptions all;
  all.clip = core::IndexBox{{0, 0, 0}, {size[0] - 1, size[1] - 1, size[2] - 1}};
  EXPECT_LT(largest_difference(drawn(all), whole), 1e-6);
  VolumeLayerOptions beside = all;  // voxels i <= 3: the ball begins at i = 4.5
  beside.clip->last[0] = 3;
  for (const float x : drawn(beside)) ASSERT_EQ(x, 0);
  // Half the ball against the ball with the other half's voxels zeroed: the same but for the
  // half-voxel slab at the cut, where the clipped rays still interpolate the voxels beyond.
  VolumeLayerOptions half = all;
  half.clip->first[0] = 30;
  core::Volume cut = b.volume;
  for (std::size_t kk = 0; kk < size[2]; ++kk)
    for (std::size_t j = 0; j < size[1]; ++j)
      for (std::size_t i = 0; i < 30; ++i) cut.voxels<float>()[cut.geometry.linear(i, j, kk)] = 0;
  const std::vector<float> clipped = drawn(half), zeroed = drawn({}, cut);
  double worst_alpha = 0, most = 0;
  for (std::size_t i = 3; i < clipped.size(); i += 4) {
    worst_alpha = std::max(worst_alpha, static_cast<double>(std::abs(clipped[i] - zeroed[i])));
    most = std::max(most, static_cast<double>(zeroed[i]));
  }
  EXPECT_GT(most, 0.5);
  EXPECT_LT(worst_alpha, 0.03);
  VolumeLayerOptions outside = all;
  outside.clip->last[2] = size[2];
  EXPECT_FALSE(VolumeLayer::create(b.volume, linear_transfer(), outside));
}

TEST_F(VolumeRendering, EveryRayThroughTheBoxIsCastFromOutsideItAndInside) {
  // A uniform volume makes each ray's opacity 1 - exp(-sigma L), L its chord through the box
  // from the camera on: from the 8 diagonals and from 4 points inside it (where the laparoscope
  // is in the CT), one 0.45 mm from a face, in grids of either handedness.
  const double value = rho0 / 4, sigma = k * value;
  const Ball b = ball();
  const core::CameraModel camera = view(b).camera;
  double worst_of_all = 0;
  for (const double handedness : {1.0, -1.0}) {
    core::VolumeGeometry g = b.volume.geometry;
    g.direction.col(2) *= handedness;
    core::Volume uniform = core::Volume::zeros(g, core::VoxelType::float32);
    for (float& x : uniform.voxels<float>()) x = static_cast<float>(value);
    auto layer = VolumeLayer::create(uniform, linear_transfer(), {Compositing::emission_absorption, 0.25, 1.0});
    ASSERT_TRUE(layer) << layer.error().message;
    const Eigen::Vector3d low = Eigen::Vector3d::Constant(-0.5);  // the voxels' faces
    const Eigen::Vector3d high = Eigen::Vector3d(static_cast<double>(g.size[0]), static_cast<double>(g.size[1]),
                                                 static_cast<double>(g.size[2])) +
                                 low;
    const Eigen::Vector3d centre = g.physical((low + high) / 2);
    const auto voxel = [&](double i, double j, double kk) { return g.physical(Eigen::Vector3d(i, j, kk)); };
    // Each camera's centre and a point it looks at; the last 0.45 mm inside a face, along it.
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> cameras{{centre, voxel(50, 0, 10)},
                                                                     {voxel(3, 50, 2), centre},
                                                                     {voxel(30, 28, 30), centre},
                                                                     {voxel(30, 28, 31.2), voxel(0, 28, 31.5)}};
    for (int octant = 0; octant < 8; ++octant) {
      const Eigen::Vector3d diagonal(octant & 1 ? 1 : -1, octant & 2 ? 1 : -1, octant & 4 ? 1 : -1);
      cameras.emplace_back(centre + 150 * g.direction * diagonal.normalized(), centre);
    }
    for (const auto& [at, towards] : cameras) {
      const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(towards - at, Eigen::Vector3d::UnitZ());
      const View v{camera, {q, -(q * at)}};
      const auto rgba = render(layer.value(), v);
      const Eigen::Vector3d o = g.index(at);
      double worst = 0;
      int crossing = 0, missing = 0;
      for (std::uint32_t w = 0; w < v.camera.height; ++w)
        for (std::uint32_t u = 0; u < v.camera.width; ++u) {
          // The chord in index space, its parameter in mm along the ray (the slabs' method).
          const Eigen::Vector3d di = g.index(at + ray_direction(v, u, w)) - o;
          double enter = 0, leave = 1e9;
          for (int a = 0; a < 3; ++a) {
            const double t0 = (low[a] - o[a]) / di[a], t1 = (high[a] - o[a]) / di[a];
            enter = std::max(enter, std::min(t0, t1)), leave = std::min(leave, std::max(t0, t1));
          }
          const double chord = std::max(0.0, leave - enter), expected = 1 - std::exp(-sigma * chord);
          worst = std::max(worst, std::abs(rgba[(std::size_t{w} * v.camera.width + u) * 4 + 3] - expected));
          (chord > 0 ? crossing : missing) += 1;
        }
      SCOPED_TRACE(testing::Message() << "handedness " << handedness << ", camera " << o.transpose() << " (voxels)");
      EXPECT_LT(worst, 1e-3);
      worst_of_all = std::max(worst_of_all, worst);
      EXPECT_GT(crossing, 1000);
      if (!g.contains(at)) {
        EXPECT_GT(missing, 1000);  // the box's outline is in view
      }
    }
  }
  std::printf("a uniform box's opacity against its chords, from 12 cameras, each handedness: worst %.6f\n",
              worst_of_all);
}

// A value beyond the transfer function's window takes its last entry, one below it its first
// (the transfer texture's edge clamps): the maximum's colour is that entry's, not a blend.
TEST_F(VolumeRendering, ValuesBeyondTheWindowTakeItsEdgeEntries) {
  const Ball b = ball();
  const View v = view(b);
  TransferFunction tf;
  tf.low = 0, tf.high = 100;
  tf.colour_sigma = {{0.2f, 0.4f, 0.6f, 1.0f}, {1, 1, 1, 0}, {0.9f, 0.5f, 0.1f, 1.0f}};
  VolumeLayerOptions mip;
  mip.compositing = Compositing::maximum_intensity;
  for (const float value : {-5000.0f, 1e6f}) {
    core::Volume uniform = core::Volume::zeros(b.volume.geometry, core::VoxelType::float32);
    for (float& x : uniform.voxels<float>()) x = value;
    auto layer = VolumeLayer::create(uniform, tf, mip);
    ASSERT_TRUE(layer) << layer.error().message;
    const Eigen::Vector4f& edge = value < 0 ? tf.colour_sigma.front() : tf.colour_sigma.back();
    const auto rgba = render(layer.value(), v);
    std::size_t drawn = 0;
    double worst = 0;
    for (std::size_t i = 0; i < rgba.size(); i += 4) {
      if (rgba[i + 3] < 0.5f) continue;
      ++drawn;
      for (int c = 0; c < 3; ++c)
        worst = std::max(worst, static_cast<double>(std::abs(rgba[i + static_cast<std::size_t>(c)] - edge[c])));
    }
    EXPECT_GT(drawn, 5000u) << value;
    EXPECT_LT(worst, 1e-6) << value;
  }
}

TEST_F(VolumeRendering, OnlyAVolumeLayerMakesA3dTexture) {
  core::CameraModel c;
  c.width = 64, c.height = 48, c.fx = c.fy = 60, c.cx = 31.5, c.cy = 23.5;
  const int before = live_objects(GlKind::texture_3d);
  {
    auto video = VideoLayer::create(c, c, V4L2_PIX_FMT_YUYV);
    ASSERT_TRUE(video);
    EXPECT_EQ(live_objects(GlKind::texture_3d), before);
    const Ball b = ball();
    auto volume = VolumeLayer::create(b.volume, linear_transfer());
    ASSERT_TRUE(volume);
    EXPECT_EQ(live_objects(GlKind::texture_3d), before + 2);  // the values and the skipping blocks' distances
    VolumeLayerOptions mip;
    mip.compositing = Compositing::maximum_intensity;  // skips nothing, so needs no blocks
    auto other = VolumeLayer::create(b.volume, linear_transfer(), mip);
    ASSERT_TRUE(other);
    EXPECT_EQ(live_objects(GlKind::texture_3d), before + 3);
  }
  EXPECT_EQ(live_objects(GlKind::texture_3d), before);
}

TEST_F(VolumeRendering, RefusesBadSettings) {
  const Ball b = ball();
  EXPECT_FALSE(VolumeLayer::create(b.volume, TransferFunction{}));
  EXPECT_FALSE(VolumeLayer::create(b.volume, linear_transfer(), {Compositing::emission_absorption, 0, 0.99}));
  EXPECT_FALSE(VolumeLayer::create(b.volume, linear_transfer(), {Compositing::emission_absorption, 0.5, 1.5}));
  for (const double block : {-1.0, std::nan("")}) {
    VolumeLayerOptions o;
    o.block_mm = block;
    const auto bad = VolumeLayer::create(b.volume, linear_transfer(), o);
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.error().message.find("skipping blocks' size"), std::string::npos) << bad.error().message;
  }
  // A volume as wide as the GL's 3D textures allow, with blocks of one voxel: the distance map
  // (two texels a block across) would be twice as wide.
  GLint largest = 0;
  glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &largest);
  core::VolumeGeometry wide;
  wide.size = {static_cast<std::size_t>(largest), 2, 2};
  const core::Volume v = core::Volume::zeros(wide, core::VoxelType::float32);
  VolumeLayerOptions single;
  single.block_mm = 1;
  const auto refused = VolumeLayer::create(v, linear_transfer(), single);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("beyond this GL's " + std::to_string(largest) + ": take larger blocks"),
            std::string::npos)
      << refused.error().message;
  single.block_mm = 2;
  EXPECT_TRUE(VolumeLayer::create(v, linear_transfer(), single));
  EXPECT_EQ(glGetError(), GLenum{GL_NO_ERROR});
}

// Blocks as near the length asked for along each axis as whole voxels make them.
TEST(EmptySpace, BlocksAreAboutAsLongAlongEachAxisInMillimetres) {
  core::VolumeGeometry g;
  g.size = {8, 8, 8};
  g.spacing_mm = {0.7, 0.7, 2.5};  // a CT's: 1.4 mm across, 2.5 along k (5 would be 3.6x 1.4)
  EXPECT_EQ(block_voxels_along(g, 1.5), (BlockVoxels{2, 2, 1}));
  EXPECT_EQ(block_voxels_along(g, 5.6), (BlockVoxels{8, 8, 2}));   // 2.24 voxels of 2.5
  EXPECT_EQ(block_voxels_along(g, 0.1), (BlockVoxels{1, 1, 1}));   // one voxel at least
  EXPECT_EQ(block_voxels_along(g, 1e30), (BlockVoxels{8, 8, 8}));  // the grid at most
  g.spacing_mm = {0.9, 0.8, 1.5};                                  // the finest need not be the first
  EXPECT_EQ(block_voxels_along(g, 4), (BlockVoxels{4, 5, 3}));     // 4.4, 5, 2.7 voxels
  g.spacing_mm = {1.2, 1.2, 1.2};
  EXPECT_EQ(block_voxels_along(g, 3.6), (BlockVoxels{3, 3, 3}));
}

// Against the definition: a block is occupied where the range of its voxels' and their one-voxel
// apron's values (all that trilinear interpolation inside it can give) meets extinction.
TEST(EmptySpace, ABlockIsOccupiedWhereTheTransferGivesItsVoxelsOrApronExtinction) {
  core::VolumeGeometry g;
  g.size = {13, 10, 7};  // no multiple of the blocks
  std::vector<float> values(g.voxel_count());
  std::mt19937 random(5);
  std::uniform_real_distribution<float> value(0, 100);
  for (float& v : values) v = value(random) < 97 ? 10 : value(random);  // mostly clear, a few of anything
  TransferFunction tf;
  tf.low = 0, tf.high = 100;
  for (int e = 0; e <= 20; ++e)
    tf.colour_sigma.emplace_back(1, 1, 1, e == 12 ? 0.5f : 0.0f);  // extinction for 55 < value < 65
  for (const BlockVoxels b : {BlockVoxels{1, 1, 1}, BlockVoxels{2, 2, 2}, BlockVoxels{3, 3, 3}, BlockVoxels{4, 4, 4},
                              BlockVoxels{2, 3, 1}, BlockVoxels{5, 1, 4}}) {
    const BlockCounts blocks = block_counts(g, b);
    const std::vector<std::uint8_t> occupied = block_occupancy(values, g, tf, b);
    ASSERT_EQ(occupied.size(), blocks[0] * blocks[1] * blocks[2]);
    std::size_t marked = 0;
    for (std::size_t bk = 0; bk < blocks[2]; ++bk)
      for (std::size_t bj = 0; bj < blocks[1]; ++bj)
        for (std::size_t bi = 0; bi < blocks[0]; ++bi) {
          float lo = 1e9f, hi = -1e9f;
          for (std::size_t kk = bk * b[2] == 0 ? 0 : bk * b[2] - 1; kk <= std::min(g.size[2] - 1, (bk + 1) * b[2]);
               ++kk)
            for (std::size_t j = bj * b[1] == 0 ? 0 : bj * b[1] - 1; j <= std::min(g.size[1] - 1, (bj + 1) * b[1]); ++j)
              for (std::size_t i = bi * b[0] == 0 ? 0 : bi * b[0] - 1; i <= std::min(g.size[0] - 1, (bi + 1) * b[0]);
                   ++i) {
                lo = std::min(lo, values[g.linear(i, j, kk)]);
                hi = std::max(hi, values[g.linear(i, j, kk)]);
              }
          const bool any = lo < 65 && hi > 55;
          ASSERT_EQ(occupied[bi + blocks[0] * (bj + blocks[1] * bk)], any)
              << "block " << bi << " " << bj << " " << bk << " of " << b[0] << " x " << b[1] << " x " << b[2];
          marked += any;
        }
    EXPECT_GT(marked, 0u);
    EXPECT_LT(marked, occupied.size());
  }
}

// Against the definition: the least chessboard distance to an occupied block onwards along
// the octant (a block m with 0 <= (m_a - b_a) s_a for each axis), plus one, capped.
TEST(EmptySpace, OctantDistancesAreTheNearestOccupiedBlockOnwards) {
  const BlockCounts size{9, 7, 5};
  std::vector<std::uint8_t> occupied(size[0] * size[1] * size[2], 0);
  std::mt19937 random(3);
  for (auto& o : occupied) o = random() % 19 == 0;
  occupied[0] = 1;  // a corner too
  for (const std::uint8_t cap : {std::uint8_t{255}, std::uint8_t{2}}) {
    const OctantDistances d = octant_distances(occupied, size, cap);
    ASSERT_EQ(d.texels.size(), 8 * occupied.size());
    std::size_t checked_far = 0;
    for (std::size_t kk = 0; kk < size[2]; ++kk)
      for (std::size_t j = 0; j < size[1]; ++j)
        for (std::size_t i = 0; i < size[0]; ++i)
          for (unsigned octant = 0; octant < 8; ++octant) {
            const std::array<long, 3> b{static_cast<long>(i), static_cast<long>(j), static_cast<long>(kk)};
            long nearest = cap;  // none onwards: the outside is clear
            for (long mk = 0; mk < static_cast<long>(size[2]); ++mk)
              for (long mj = 0; mj < static_cast<long>(size[1]); ++mj)
                for (long mi = 0; mi < static_cast<long>(size[0]); ++mi) {
                  const std::array<long, 3> m{mi, mj, mk};
                  if (!occupied[static_cast<std::size_t>(mi) +
                                size[0] * (static_cast<std::size_t>(mj) + size[1] * static_cast<std::size_t>(mk))])
                    continue;
                  long distance = 0;
                  bool onwards = true;
                  for (std::size_t a = 0; a < 3; ++a) {
                    const long step = (m[a] - b[a]) * (octant & (1u << a) ? 1 : -1);
                    onwards = onwards && step >= 0;
                    distance = std::max(distance, step);
                  }
                  if (onwards) nearest = std::min(nearest, distance);
                }
            ASSERT_EQ(d.at(i, j, kk, octant), nearest)
                << i << " " << j << " " << kk << " octant " << octant << " cap " << int{cap};
            checked_far += nearest >= 2;
          }
    EXPECT_GT(checked_far, 500u);  // leaps of more than a block are checked, not only neighbours
  }
  const OctantDistances clear = octant_distances(std::vector<std::uint8_t>(8, 0), {2, 2, 2}, 40);
  for (const std::uint8_t x : clear.texels) EXPECT_EQ(x, 40);
}

}  // namespace
}  // namespace lapnav::render
