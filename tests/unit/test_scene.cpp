// The scene renderer (render/scene.hpp) on the simulated liver: GL objects only for the layers a
// scene lists, the video alone when there is no pose, and golden images of the overlay.
#include "lapnav/render/scene.hpp"

#include <linux/videodev2.h>

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "counted_new.hpp"
#include "gl_fixture.hpp"
#include "golden_image.hpp"
#include "lapnav/core/volume/label_surface.hpp"
#include "lapnav/render/render_target.hpp"
#include "lapnav/sim/liver_phantom.hpp"

namespace lapnav::render {
namespace {

constexpr std::uint32_t W = 192, H = 144;

const sim::LiverPhantom& phantom() {
  static const sim::LiverPhantom p = sim::make_liver_phantom(sim::LiverPhantomOptions::coarse());
  return p;
}

core::CameraModel corrected() {
  core::CameraModel c;
  c.width = W, c.height = H, c.fx = 170, c.fy = 170, c.cx = 95.5, c.cy = 71.5;
  return c;
}

core::CameraModel lens() {
  core::CameraModel c = corrected();
  c.k1 = -0.25;
  c.k2 = 0.08;
  return c;
}

// The camera 150 mm in front of the liver, looking posterior: image right is the patient's left
// (+x, LPS), image down is inferior (-z).
core::Pose T_camera_ct() {
  Eigen::Matrix3d R_ct_camera;
  R_ct_camera.col(0) = Eigen::Vector3d::UnitX();
  R_ct_camera.col(1) = -Eigen::Vector3d::UnitZ();
  R_ct_camera.col(2) = Eigen::Vector3d::UnitY();
  const core::Pose T_ct_camera{Eigen::Quaterniond(R_ct_camera), phantom().liver_centre_mm - Eigen::Vector3d(0, 150, 0)};
  return T_ct_camera.inverse();
}

std::vector<LabelMesh> label_meshes(std::initializer_list<std::uint16_t> values) {
  std::vector<LabelMesh> meshes;
  for (const std::uint16_t value : values) {
    core::LabelSurfaceOptions o;
    o.triangle_budget = 20000;
    auto s = core::label_surface(phantom().labels, value, o);
    EXPECT_TRUE(s) << s.error().message;
    const core::Label* l = phantom().table.find(value);
    meshes.push_back({std::move(s.value().mesh), Eigen::Vector3f(l->colour[0], l->colour[1], l->colour[2]) / 255.0f,
                      static_cast<float>(l->opacity)});
  }
  return meshes;
}

// Contrast-filled vessels (140..220 HU) in red; everything else clear.
SceneVolume vessels_volume() {
  SceneVolume v;
  v.volume = &phantom().ct;
  v.transfer.low = -200;
  v.transfer.high = 400;
  for (int hu = -200; hu <= 400; hu += 10)
    v.transfer.colour_sigma.emplace_back(0.9f, 0.3f, 0.3f, hu >= 140 && hu <= 220 ? 0.2f : 0.0f);
  v.options.step_mm = 1;
  return v;
}

// A smooth pink "tissue" frame, RGB24.
std::vector<std::uint8_t> tissue_rgb() {
  std::vector<std::uint8_t> rgb(std::size_t{W} * H * 3);
  for (std::uint32_t y = 0; y < H; ++y)
    for (std::uint32_t x = 0; x < W; ++x) {
      const double s = 0.5 + 0.5 * std::sin(0.07 * x + 0.05 * y);
      std::uint8_t* p = &rgb[(std::size_t{y} * W + x) * 3];
      p[0] = static_cast<std::uint8_t>(150 + 80 * s);
      p[1] = static_cast<std::uint8_t>(70 + 40 * s);
      p[2] = static_cast<std::uint8_t>(70 + 30 * s);
    }
  return rgb;
}

camera::Frame rgb_frame(const std::vector<std::uint8_t>& rgb) {
  camera::Frame f;
  f.fourcc = V4L2_PIX_FMT_RGB24;
  f.width = W;
  f.height = H;
  f.bytesperline = W * 3;
  f.data = rgb;
  return f;
}

std::vector<std::uint8_t> render(const SceneRenderer& scene, const std::optional<core::Pose>& pose,
                                 const HudState& hud = {}, std::span<const ToolDrawing> tools = {}) {
  auto target = RenderTarget::create(W, H);
  EXPECT_TRUE(target);
  target.value().bind();
  scene.draw(pose, hud, tools);
  return target.value().read_rgba8();
}

class Scene : public GlTest {};

struct Counts {
  int textures_2d, textures_3d, programs, framebuffers, buffers;
  static Counts now() {
    return {live_objects(GlKind::texture_2d), live_objects(GlKind::texture_3d), live_objects(GlKind::program),
            live_objects(GlKind::framebuffer), live_objects(GlKind::buffer)};
  }
  Counts operator-(const Counts& o) const {
    return {textures_2d - o.textures_2d, textures_3d - o.textures_3d, programs - o.programs,
            framebuffers - o.framebuffers, buffers - o.buffers};
  }
};

Counts made_by(const SceneLayers& layers) {
  const Counts before = Counts::now();
  const auto scene = SceneRenderer::create(corrected(), layers);
  EXPECT_TRUE(scene) << scene.error().message;
  return Counts::now() - before;
}

TEST_F(Scene, MakesGlObjectsOnlyForTheLayersItLists) {
  SceneLayers video_only;
  video_only.video = SceneVideo{lens(), V4L2_PIX_FMT_RGB24, {}};
  SceneLayers labels_only;
  labels_only.labels = label_meshes({sim::tumour});
  SceneLayers volume_only;
  volume_only.volume = vessels_volume();
  SceneLayers all = labels_only;
  all.video = video_only.video;
  all.volume = volume_only.volume;

  const Counts video = made_by(video_only), labels = made_by(labels_only), volume = made_by(volume_only),
               every = made_by(all);
  // No volume: no 3D texture and no ray-casting program.
  EXPECT_EQ(video.textures_3d, 0);
  EXPECT_EQ(labels.textures_3d, 0);
  EXPECT_EQ(volume.textures_3d, 2);  // the CT and its empty-space blocks
  EXPECT_EQ(volume.programs, 1);
  EXPECT_EQ(volume.buffers, 0);
  // No labels: no mesh buffers, no OIT targets.
  EXPECT_EQ(video.buffers, 1);  // the undistortion grid
  EXPECT_EQ(volume.framebuffers, 0);
  EXPECT_EQ(labels.buffers, 2);
  EXPECT_EQ(labels.programs, 2);
  // A scene of every layer is exactly their sum.
  EXPECT_EQ(every.textures_2d, video.textures_2d + labels.textures_2d + volume.textures_2d);
  EXPECT_EQ(every.programs, video.programs + labels.programs + volume.programs);
  EXPECT_EQ(every.framebuffers, video.framebuffers + labels.framebuffers + volume.framebuffers);
  EXPECT_EQ(every.buffers, video.buffers + labels.buffers + volume.buffers);
  // And all of it is released with the scene.
  EXPECT_EQ(live_objects(GlKind::texture_3d), 0);
}

TEST_F(Scene, WithoutAPoseOnlyTheVideoIsDrawn) {
  SceneLayers layers;
  layers.video = SceneVideo{lens(), V4L2_PIX_FMT_RGB24, {}};
  SceneLayers with_labels = layers;
  with_labels.labels = label_meshes({sim::tumour});
  auto video = SceneRenderer::create(corrected(), layers);
  auto overlay = SceneRenderer::create(corrected(), with_labels);
  ASSERT_TRUE(video && overlay);
  const std::vector<std::uint8_t> rgb = tissue_rgb();
  ASSERT_TRUE(video.value().upload(rgb_frame(rgb)));
  ASSERT_TRUE(overlay.value().upload(rgb_frame(rgb)));
  EXPECT_EQ(render(overlay.value(), std::nullopt), render(video.value(), std::nullopt));
  const std::vector<std::uint8_t> shown = render(overlay.value(), T_camera_ct()),
                                  plain = render(video.value(), T_camera_ct());
  std::size_t changed = 0;
  for (std::size_t p = 0; p < shown.size(); p += 4) changed += shown[p] != plain[p] || shown[p + 2] != plain[p + 2];
  EXPECT_GT(changed, 200u);  // the tumour's disc, some 14 mm across at 150 mm
  SceneLayers no_video;
  auto none = SceneRenderer::create(corrected(), no_video);
  ASSERT_TRUE(none);
  EXPECT_FALSE(none.value().upload(rgb_frame(rgb)));
}

TEST_F(Scene, MakingLayersLeavesTheCallersTargetBound) {
  auto target = RenderTarget::create(W, H);
  ASSERT_TRUE(target);
  target.value().bind();
  SceneLayers layers;
  layers.video = SceneVideo{lens(), V4L2_PIX_FMT_RGB24, {}};
  layers.volume = vessels_volume();
  layers.labels = label_meshes({sim::tumour});
  auto scene = SceneRenderer::create(corrected(), layers);
  ASSERT_TRUE(scene);
  auto other = RenderTarget::create(8, 8);
  ASSERT_TRUE(other);
  ASSERT_TRUE(scene.value().upload(rgb_frame(tissue_rgb())));
  scene.value().draw(T_camera_ct());  // into `target`, bound before all of that
  EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
  EXPECT_EQ(target.value().read_rgba8(), render(scene.value(), T_camera_ct()));
}

TEST_F(Scene, ToolTipAndShaftLandWhereTheyProject) {
  SceneLayers layers;
  layers.hud = HudFont{HudFont{}.path, 8};  // small: its status band stays below the tool
  auto scene = SceneRenderer::create(corrected(), layers);
  ASSERT_TRUE(scene);
  const core::Pose T = T_camera_ct();
  const core::Pose T_ct_camera = T.inverse();
  // A tip 120 mm ahead, up and left of the image centre, its shaft going right and back.
  ToolDrawing tool;
  tool.tip_mm = T_ct_camera.apply(Eigen::Vector3d(-12, -14, 120));
  tool.shaft_direction = T_ct_camera.rotation * Eigen::Vector3d(1, 0.1, 0.3).normalized();
  tool.shaft_mm = 60;
  const auto pixel = [&](const Eigen::Vector3d& ct) {
    const Eigen::Vector3d c = T.apply(ct);
    return corrected().to_pixel(c.head<2>() / c.z());
  };
  const Eigen::Vector2d tip = pixel(tool.tip_mm), end = pixel(tool.tip_mm + tool.shaft_mm * tool.shaft_direction);
  const std::vector<ToolDrawing> tools{tool};
  const std::vector<std::uint8_t> image = render(scene.value(), T, {}, tools);
  Eigen::Vector2d green = Eigen::Vector2d::Zero();
  double n = 0, worst_off_shaft = 0;
  for (std::uint32_t y = 0; y < H / 2; ++y)
    for (std::uint32_t x = 0; x < W; ++x) {
      const std::uint8_t* p = &image[4 * (std::size_t{y} * W + x)];
      const Eigen::Vector2d c(x, y);
      if (p[1] > 200 && p[0] < 100) green += c, n += 1;
      if (p[0] > 150 && p[1] > 150 && p[2] > 150) {  // the shaft's grey: within its 4 px width of the segment
        const Eigen::Vector2d d = end - tip;
        const double t = std::clamp((c - tip).dot(d) / d.squaredNorm(), 0.0, 1.0);
        worst_off_shaft = std::max(worst_off_shaft, (c - (tip + t * d)).norm());
      }
    }
  ASSERT_GT(n, 40);
  EXPECT_LT((green / n - tip).norm(), 0.5) << (green / n).transpose() << " against " << tip.transpose();
  EXPECT_LT(worst_off_shaft, 3.0);
  // Behind the camera: nothing; without a pose: nothing either.
  ToolDrawing behind = tool;
  behind.tip_mm = T_ct_camera.apply(Eigen::Vector3d(0, 0, -50));
  behind.shaft_direction = T_ct_camera.rotation * Eigen::Vector3d(0, 0, -1);
  const std::vector<ToolDrawing> hidden{behind};
  EXPECT_EQ(render(scene.value(), T, {}, hidden), render(scene.value(), T));
  EXPECT_EQ(render(scene.value(), std::nullopt, {}, tools), render(scene.value(), std::nullopt));
  EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
}

// The CT frame is the camera's here: a dense ball 150 mm ahead (centre `ball`), and labels: 1 a
// ball behind it on the same line of sight, 2 one in front of it, a little aside.
struct BallScene {
  Eigen::Vector3d ball, behind, in_front;
  core::Volume dense, labels;
  SceneVolume opaque;

  BallScene() : ball(0, 0, 150), behind(0, 0, 180), in_front(5, 0, 120) {
    core::VolumeGeometry g;
    g.size = {40, 40, 100};
    g.origin_mm = {-19.5, -19.5, 100};
    dense = core::Volume::zeros(g, core::VoxelType::float32);
    labels = core::Volume::zeros(g, core::VoxelType::uint8);
    for (std::size_t k = 0; k < g.size[2]; ++k)
      for (std::size_t j = 0; j < g.size[1]; ++j)
        for (std::size_t i = 0; i < g.size[0]; ++i) {
          const Eigen::Vector3d p =
              g.physical(Eigen::Vector3d(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)));
          dense.voxels<float>()[g.linear(i, j, k)] = (p - ball).norm() < 10 ? 1.0f : 0.0f;
          labels.voxels<std::uint8_t>()[g.linear(i, j, k)] = (p - behind).norm() < 5     ? 1
                                                             : (p - in_front).norm() < 4 ? 2
                                                                                         : 0;
        }
    opaque.volume = &dense;
    opaque.transfer.low = 0, opaque.transfer.high = 1;
    opaque.transfer.colour_sigma = {
        {0.5f, 0.5f, 0.5f, 0}, {0.5f, 0.5f, 0.5f, 0}, {0.5f, 0.5f, 0.5f, 5}};  // opaque within 1 mm
  }
  std::vector<LabelMesh> meshes() const {
    std::vector<LabelMesh> m;
    for (const std::uint16_t value : {std::uint16_t{1}, std::uint16_t{2}})
      m.push_back({core::label_surface(labels, value).value().mesh, Eigen::Vector3f(0, 1, 0), 0.8f});
    return m;
  }
};

TEST_F(Scene, LabelsBehindWhereTheVolumeIsOpaqueAreHidden) {
  const BallScene scene;
  for (const int spacing : {1, 4}) {  // a ray every pixel, and every 4th: the depth spreads too
    SceneLayers volume_only, both, labels_only;
    volume_only.volume = scene.opaque;
    volume_only.volume->ray_spacing_px = spacing;
    both.volume = volume_only.volume;
    both.labels = scene.meshes();
    labels_only.labels = both.labels;
    const core::Pose camera_is_ct;
    const auto image = [&](const SceneLayers& l) {
      return render(SceneRenderer::create(corrected(), l).value(), camera_is_ct);
    };
    const std::vector<std::uint8_t> v = image(volume_only), vl = image(both), l = image(labels_only);
    const auto at = [&](const std::vector<std::uint8_t>& rgba, const Eigen::Vector3d& p) {
      const Eigen::Vector2d px = corrected().to_pixel(p.head<2>() / p.z());
      return &rgba[4 *
                   (static_cast<std::size_t>(std::lround(px.y())) * W + static_cast<std::size_t>(std::lround(px.x())))];
    };
    // Behind: hidden by the ball, though drawn where there is no volume.
    EXPECT_GT(at(l, scene.behind)[1], 150) << spacing;
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(at(vl, scene.behind)[c], at(v, scene.behind)[c], 1) << c << ", spacing " << spacing;
    // In front: over the ball.
    EXPECT_GT(at(vl, scene.in_front)[1], at(v, scene.in_front)[1] + 60) << spacing;
  }
}

// Fewer rays (render/volume_image.hpp) draw the volume where a ray a pixel does: the centroid
// and area of a soft blob's image (its coverage, summed), on an overlay whose size no spacing
// divides, its principal point off centre and the blob off the axis. The blob's image is smooth
// (a Gaussian of 6 mm, 7 px, sigma rising with the value), so that a few rays across it hold
// it: what differs is how the rays are placed and spread.
TEST_F(Scene, FewerRaysDrawTheVolumeWhereARayAPixelDoes) {
  core::CameraModel odd;
  odd.width = 191, odd.height = 143, odd.fx = 170, odd.fy = 168, odd.cx = 101.3, odd.cy = 66.8;
  const Eigen::Vector3d blob(-6, 4, 150);
  core::VolumeGeometry g;
  g.size = {60, 60, 60};
  g.origin_mm = blob - Eigen::Vector3d::Constant(29.5);
  core::Volume soft = core::Volume::zeros(g, core::VoxelType::float32);
  for (std::size_t k = 0; k < g.size[2]; ++k)
    for (std::size_t j = 0; j < g.size[1]; ++j)
      for (std::size_t i = 0; i < g.size[0]; ++i) {
        const Eigen::Vector3d p =
            g.physical(Eigen::Vector3d(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)));
        soft.voxels<float>()[g.linear(i, j, k)] = static_cast<float>(std::exp(-(p - blob).squaredNorm() / (2 * 36.0)));
      }
  SceneVolume grey;
  grey.volume = &soft;
  grey.transfer.low = 0, grey.transfer.high = 1;
  grey.transfer.colour_sigma = {{0.5f, 0.5f, 0.5f, 0}, {0.5f, 0.5f, 0.5f, 0.1f}};
  struct Moments {
    double area = 0;
    Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  };
  const auto moments = [&](int spacing) {
    SceneLayers layers;
    layers.volume = grey;
    layers.volume->ray_spacing_px = spacing;
    auto renderer = SceneRenderer::create(odd, layers);
    EXPECT_TRUE(renderer) << renderer.error().message;
    auto target = RenderTarget::create(odd.width, odd.height);
    target.value().bind();
    renderer.value().draw(core::Pose{});
    EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
    const std::vector<std::uint8_t> rgba = target.value().read_rgba8();
    Moments m;
    for (std::uint32_t y = 0; y < odd.height; ++y)
      for (std::uint32_t x = 0; x < odd.width; ++x) {
        const double a = rgba[4 * (std::size_t{y} * odd.width + x)] / 127.5;  // grey 0.5 over the black of no video
        m.area += a;
        m.centroid += a * Eigen::Vector2d(x, y);
      }
    m.centroid /= m.area;
    return m;
  };
  const Moments every = moments(1);
  EXPECT_LT((every.centroid - odd.to_pixel(blob.head<2>() / blob.z())).norm(),
            0.1);  // where the blob's centre projects
  for (const int spacing : {2, 3, 4, 8}) {
    const Moments fewer = moments(spacing);
    std::printf("ray spacing %d: centroid %.3f px from a ray a pixel's, area %.4f of it\n", spacing,
                (fewer.centroid - every.centroid).norm(), fewer.area / every.area);
    // Within 0.02 px for each pixel between rays (half a pixel off at the grid's edges would be
    // 0.5 px and more); the area within 2 %, the 8-bit images' rounding in the blob's faint tails.
    EXPECT_LT((fewer.centroid - every.centroid).norm(), 0.02 * spacing) << spacing;
    EXPECT_NEAR(fewer.area / every.area, 1, 0.02) << spacing;
  }
}

TEST_F(Scene, RefusesARaySpacingItCannotDraw) {
  for (const int spacing : {0, -2, VolumeImage::max_spacing_px + 1}) {
    SceneLayers layers;
    layers.volume = vessels_volume();
    layers.volume->ray_spacing_px = spacing;
    const auto scene = SceneRenderer::create(corrected(), layers);
    ASSERT_FALSE(scene) << spacing;
    EXPECT_NE(
        scene.error().message.find("the volume's rays must be 1 to 8 pixels apart, not " + std::to_string(spacing)),
        std::string::npos)
        << scene.error().message;
  }
  // Alone, the volume image is for fewer rays than pixels only.
  const auto one = VolumeImage::create(corrected(), 1);
  ASSERT_FALSE(one);
  EXPECT_NE(one.error().message.find("the rays' spacing must be 2 to 8 pixels, not 1"), std::string::npos)
      << one.error().message;
}

// The loop allocates nothing per frame (docs/architecture.md "The real-time loop"). Every layer, a tool and the HUD; a
// frame with a pose, one without (the banner) and the "no video" screen. The sequence runs twice first: for GL's
// objects, the texts' storage, and llvmpipe's shaders for the state each step leaves to the next (LLVM compiles them
// with operator new, which is counted); then counted.
TEST_F(Scene, AFrameOfTheWholeOverlayAllocatesNothingOnceDrawn) {
  SceneLayers layers;
  layers.video = SceneVideo{lens(), V4L2_PIX_FMT_RGB24, {}};
  layers.volume = vessels_volume();
  layers.labels = label_meshes({sim::portal_vein, sim::tumour});
  layers.hud = HudFont{HudFont{}.path, 11};
  for (const int spacing : {1, 2}) {  // the volume's rays: one a pixel, and fewer spread over them
    layers.volume->ray_spacing_px = spacing;
    auto scene = SceneRenderer::create(corrected(), layers);
    ASSERT_TRUE(scene);
    const std::vector<std::uint8_t> rgb = tissue_rgb();
    ToolDrawing tool;
    tool.tip_mm = T_camera_ct().inverse().apply(Eigen::Vector3d(-12, -14, 120));
    tool.nearest_mm = tool.tip_mm + Eigen::Vector3d(5, 0, 0);
    const std::vector<ToolDrawing> tools{tool};
    HudState hud;
    hud.tracking = "tracking";
    hud.tip_nearest = "portal vein";
    hud.hidden_because = "the camera's sensor pose is too old for this frame (180 ms, limit 100 ms)";
    auto target = RenderTarget::create(W, H);
    ASSERT_TRUE(target);
    const auto frames = [&] {
      target.value().bind();
      ASSERT_TRUE(scene.value().upload(rgb_frame(rgb)));
      scene.value().draw(T_camera_ct(), hud, tools);
      scene.value().draw(std::nullopt, hud, tools);
      scene.value().draw_no_video(hud);
    };
    frames();
    frames();
    for (const double ms : {14.0, 181.0, 2345.0}) {
      hud.pose_age_ms = hud.latency_ms = hud.tip_distance_mm = ms;
      hud.frames_per_second = ms / 9;
      const std::size_t before = testing::new_calls();
      frames();
      EXPECT_EQ(testing::new_calls() - before, 0u) << ms << " ms, ray spacing " << spacing;
    }
  }
}

TEST_F(Scene, GoldenLiverLabels) {
  SceneLayers layers;
  layers.labels = label_meshes({sim::liver, sim::portal_vein, sim::hepatic_vein, sim::tumour});
  const auto scene = SceneRenderer::create(corrected(), layers);
  ASSERT_TRUE(scene);
  EXPECT_TRUE(testing::matches_golden("liver_labels", W, H, render(scene.value(), T_camera_ct())));
}

TEST_F(Scene, GoldenLiverOverlayOnVideo) {
  SceneLayers layers;
  layers.video = SceneVideo{lens(), V4L2_PIX_FMT_RGB24, {}};
  layers.volume = vessels_volume();
  layers.labels = label_meshes({sim::tumour});
  layers.hud = HudFont{"/usr/share/fonts/truetype/dejavu/DejaVuSansMono.ttf", 11};
  auto scene = SceneRenderer::create(corrected(), layers);
  ASSERT_TRUE(scene);
  ASSERT_TRUE(scene.value().upload(rgb_frame(tissue_rgb())));
  HudState hud;
  hud.tracking = "tracking ok";
  hud.pose_age_ms = 14, hud.fre_mm = 0.82, hud.frames_per_second = 25.1, hud.latency_ms = 61;
  EXPECT_TRUE(testing::matches_golden("liver_overlay", W, H, render(scene.value(), T_camera_ct(), hud)));
  hud.hidden_because = "pose 180 ms old";
  EXPECT_TRUE(testing::matches_golden("liver_overlay_hidden", W, H, render(scene.value(), std::nullopt, hud)));
}

}  // namespace
}  // namespace lapnav::render
