// The renderer's ground: a headless GL ES 3 context, offscreen targets read back in
// image order, GL objects counted, and the camera: a CT point drawn by GL lands where
// cv::projectPoints (and core::CameraModel, for skew) puts it.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <thread>

#include "gl_fixture.hpp"
#include "lapnav/render/camera_projection.hpp"
#include "lapnav/render/render_target.hpp"

namespace lapnav::render {
namespace {

using Gl = GlTest;

// Draws the triangles (x, y, z) of `vertices` (CT millimetres) through `ct_to_clip`; the
// fragment's colour is its interpolated CT point.
void draw_ct_points(const std::vector<float>& vertices, const Eigen::Matrix4d& ct_to_clip) {
  static const char* vertex = R"(#version 300 es
    uniform highp mat4 ct_to_clip;
    in highp vec3 ct;
    out highp vec3 ct_point;
    void main() { ct_point = ct; gl_Position = ct_to_clip * vec4(ct, 1.0); })";
  static const char* fragment = R"(#version 300 es
    precision highp float;
    in highp vec3 ct_point;
    out vec4 colour;
    void main() { colour = vec4(ct_point, 1.0); })";
  auto program = make_program("ct points", vertex, fragment);
  ASSERT_TRUE(program) << program.error().message;
  glUseProgram(program.value().name());
  const Eigen::Matrix4f m = ct_to_clip.cast<float>();
  glUniformMatrix4fv(glGetUniformLocation(program.value().name(), "ct_to_clip"), 1, GL_FALSE,
                     m.data());  // column-major, as Eigen
  GlObject buffer = make_buffer();
  glBindBuffer(GL_ARRAY_BUFFER, buffer.name());
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices.size() * sizeof(float)), vertices.data(),
               GL_STATIC_DRAW);
  const auto location = static_cast<GLuint>(glGetAttribLocation(program.value().name(), "ct"));
  glEnableVertexAttribArray(location);
  glVertexAttribPointer(location, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
  glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(vertices.size() / 3));
  glDisableVertexAttribArray(location);
  ASSERT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
}

TEST_F(Gl, ContextIsGlEs3) {
  EXPECT_NE(context_->description().find("OpenGL ES 3"), std::string::npos) << context_->description();
}

// Contexts share their display; ending one must not end the others' (eglTerminate would).
TEST_F(Gl, ContextsOnOneDisplayOutliveEachOther) {
  const auto clears_to = [](float red) {
    auto target = RenderTarget::create(4, 4);
    if (!target) return false;
    target.value().bind();
    glClearColor(red, 0, 0, 1);
    glClear(GL_COLOR_BUFFER_BIT);
    return target.value().read_rgba8()[0] == static_cast<std::uint8_t>(std::lround(red * 255));
  };
  bool second_drew = false;
  std::thread other([&] {  // a context of its own is current on this thread alone
    auto first = EglContext::create_headless();
    auto second = EglContext::create_headless();
    if (!first || !second) return;
    first.value().reset();  // `second` is current here; `first` goes
    second_drew = clears_to(0.6f);
  });
  other.join();
  EXPECT_TRUE(second_drew);
  EXPECT_TRUE(clears_to(0.2f));  // and this thread's context, the fixture's, still draws
}

TEST_F(Gl, ReadBackIsTopRowFirstAndExact) {
  auto target = RenderTarget::create(64, 48);
  ASSERT_TRUE(target) << target.error().message;
  target.value().bind();
  glClearColor(0.0f, 0.0f, 1.0f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  glEnable(GL_SCISSOR_TEST);
  glScissor(0, 24, 64, 24);  // GL's upper half
  glClearColor(1.0f, 0.0f, 0.0f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  glDisable(GL_SCISSOR_TEST);
  const auto pixels = target.value().read_rgba8();
  ASSERT_EQ(pixels.size(), 64u * 48u * 4u);
  for (std::size_t row : {0u, 23u, 24u, 47u}) {
    const std::uint8_t* p = &pixels[row * 64 * 4 + 10 * 4];
    EXPECT_EQ(p[0], row < 24 ? 255 : 0) << "row " << row;
    EXPECT_EQ(p[2], row < 24 ? 0 : 255) << "row " << row;
    EXPECT_EQ(p[3], 255);
  }
}

TEST_F(Gl, ObjectsAreCountedWhileTheyLive) {
  const int textures = live_objects(GlKind::texture_2d), framebuffers = live_objects(GlKind::framebuffer);
  {
    auto target = RenderTarget::create(16, 16);
    ASSERT_TRUE(target);
    EXPECT_EQ(live_objects(GlKind::texture_2d), textures + 1);
    EXPECT_EQ(live_objects(GlKind::framebuffer), framebuffers + 1);
    EXPECT_EQ(live_objects(GlKind::texture_3d), 0);  // nothing here asked for a volume
  }
  EXPECT_EQ(live_objects(GlKind::texture_2d), textures);
  EXPECT_EQ(live_objects(GlKind::framebuffer), framebuffers);
}

TEST_F(Gl, ShaderErrorsCarryTheCompilerLog) {
  auto p = make_program("broken", "#version 300 es\nvoid main() { gl_Position = undefined_thing; }",
                        "#version 300 es\nvoid main() {}");
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().message.find("broken vertex shader does not compile: "), std::string::npos) << p.error().message;
  EXPECT_NE(p.error().message.find("undefined_thing"), std::string::npos) << p.error().message;
}

struct Scene {
  core::CameraModel camera;
  core::Pose T_camera_ct;
  std::vector<float> triangles;  // CT mm
};

// An oblique plane of the CT (LPS, far from the origin, as a scanner puts it) 250-400 mm in
// front of a 768 x 576 laparoscope.
Scene oblique_scene(double skew) {
  Scene s;
  s.camera.width = 768;
  s.camera.height = 576;
  s.camera.fx = 640.5;
  s.camera.fy = 655.25;
  s.camera.cx = 390.3;
  s.camera.cy = 270.8;
  s.camera.skew = skew;
  const Eigen::Quaterniond q(Eigen::AngleAxisd(2.1, Eigen::Vector3d(0.3, -1, 0.4).normalized()));
  const Eigen::Vector3d centre_ct(-120, -250, -160);
  s.T_camera_ct = {q, Eigen::Vector3d(0, 0, 320) - q * centre_ct};
  const Eigen::Vector3d a = s.T_camera_ct.inverse().apply(Eigen::Vector3d(-400, -300, 250)),
                        b = s.T_camera_ct.inverse().apply(Eigen::Vector3d(400, -300, 400)),
                        c = s.T_camera_ct.inverse().apply(Eigen::Vector3d(400, 300, 300)),
                        d = s.T_camera_ct.inverse().apply(Eigen::Vector3d(-400, 300, 260));
  for (const Eigen::Vector3d& p : {a, b, c, a, c, d})
    for (int i = 0; i < 3; ++i) s.triangles.push_back(static_cast<float>(p[i]));
  return s;
}

// Over every pixel the plane covers, the distance (px) from the pixel's centre to the
// projection of the CT point GL interpolated there.
template <class Project>
std::pair<double, std::size_t> worst_offset(const Scene& s, Project project) {
  auto target = RenderTarget::create(s.camera.width, s.camera.height, ColourFormat::rgba32f);
  EXPECT_TRUE(target) << (target ? "" : target.error().message);
  if (!target) return {1e9, 0};
  target.value().bind();
  glClearColor(0, 0, 0, 0);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  draw_ct_points(s.triangles, gl_ct_to_clip(s.camera, s.T_camera_ct, 10, 2000));
  const auto pixels = target.value().read_rgba32f();
  std::vector<cv::Point3d> points;
  std::vector<cv::Point2d> centres;
  for (std::uint32_t v = 0; v < s.camera.height; ++v)
    for (std::uint32_t u = 0; u < s.camera.width; ++u) {
      const float* p = &pixels[(std::size_t{v} * s.camera.width + u) * 4];
      if (p[3] != 1.0f) continue;
      points.emplace_back(p[0], p[1], p[2]);
      centres.emplace_back(u, v);
    }
  const std::vector<cv::Point2d> projected = project(points);
  double worst = 0;
  for (std::size_t i = 0; i < points.size(); ++i) worst = std::max(worst, cv::norm(projected[i] - centres[i]));
  return {worst, points.size()};
}

TEST_F(Gl, CtPointsLandWhereOpenCvProjectsThem) {
  const Scene s = oblique_scene(0);
  const Eigen::Matrix3d r = s.T_camera_ct.rotation.toRotationMatrix();
  cv::Mat rotation(3, 3, CV_64F), rvec,
      tvec = (cv::Mat_<double>(3, 1) << s.T_camera_ct.translation_mm.x(), s.T_camera_ct.translation_mm.y(),
              s.T_camera_ct.translation_mm.z());
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) rotation.at<double>(i, j) = r(i, j);
  cv::Rodrigues(rotation, rvec);
  const cv::Mat k = (cv::Mat_<double>(3, 3) << s.camera.fx, 0, s.camera.cx, 0, s.camera.fy, s.camera.cy, 0, 0, 1);
  const auto [worst, covered] = worst_offset(s, [&](const std::vector<cv::Point3d>& points) {
    std::vector<cv::Point2d> out;
    cv::projectPoints(points, rvec, tvec, k, cv::noArray(), out);
    return out;
  });
  EXPECT_GT(covered, 100000u);  // most of the image
  EXPECT_LT(worst, 0.25);       // a quarter pixel: the overlay's budget
  std::printf("GL against cv::projectPoints: worst %.4f px over %zu pixels\n", worst, covered);
}

TEST_F(Gl, SkewIsTheCameraModelsToo) {
  const Scene s = oblique_scene(3.5);  // OpenCV's projectPoints has no skew: eq. 4.5 itself is the judge
  const auto [worst, covered] = worst_offset(s, [&](const std::vector<cv::Point3d>& points) {
    std::vector<cv::Point2d> out;
    for (const auto& p : points) {
      const auto px = s.camera.project(s.T_camera_ct.apply(Eigen::Vector3d(p.x, p.y, p.z)));
      out.emplace_back(px ? px->x() : 1e9, px ? px->y() : 1e9);
    }
    return out;
  });
  EXPECT_GT(covered, 100000u);
  EXPECT_LT(worst, 0.25);
}

}  // namespace
}  // namespace lapnav::render
