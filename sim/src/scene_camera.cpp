#include "lapnav/sim/scene_camera.hpp"

#include <GLES3/gl3.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "lapnav/core/volume/label_surface.hpp"
#include "lapnav/render/camera_projection.hpp"
#include "lapnav/render/egl_context.hpp"
#include "lapnav/render/shader_parts.hpp"
#include "lapnav/sim/test_pattern.hpp"

namespace lapnav::sim {
namespace {

// Lit as the overlay's layers light (shader_parts.hpp), with the scope's light falling off.
const std::string surface_fragment = std::string(R"(#version 300 es
precision highp float;)") + render::headlight_glsl +
                                     R"(
uniform int positions;  // 1: the CT point instead of the colour
in vec3 in_ct;
in vec3 in_camera;
in vec3 camera_normal;
out vec4 result;
void main() {
  if (positions == 1) {
    result = vec4(in_ct, 1.0);
    return;
  }
  vec3 tissue = vec3(0.8, 0.36, 0.3) * (0.85 + 0.15 * sin(0.9 * in_ct.x) * sin(0.7 * in_ct.y) * sin(0.8 * in_ct.z));
  float light = min(1.0, pow(150.0 / length(in_camera), 2.0));
  result = vec4(headlight(tissue, camera_normal, normalize(-in_camera)) * light, 1.0);
})";

const char* const distort_fragment = R"(#version 300 es
precision highp float;
uniform highp sampler2D image;  // the pinhole image
uniform highp sampler2D map;    // per lens pixel: where in it (texture coordinates), or < 0
uniform float height;
uniform vec4 background;
out vec4 result;
void main() {
  ivec2 pixel = ivec2(int(gl_FragCoord.x), int(height) - 1 - int(gl_FragCoord.y));  // row 0 at the top
  vec2 at = texelFetch(map, pixel, 0).xy;
  result = at.x < 0.0 ? background : texture(image, at);
})";

const Eigen::Vector4f wall(0.2f, 0.04f, 0.04f, 1);

// The pinhole image, sampled bilinearly at each lens pixel's ray.
core::Result<render::RenderTarget> pinhole_target(const core::CameraModel& pinhole, render::ColourFormat format) {
  auto target = render::RenderTarget::create(pinhole.width, pinhole.height, format);
  if (target) target.value().sample_bilinearly();
  return target;
}

}  // namespace

core::Result<SceneCamera> SceneCamera::create(const LiverPhantom& phantom, const core::CameraModel& lens,
                                              const SceneCameraOptions& options) {
  if (lens.width == 0 || lens.height == 0) return core::invalid("scene camera", "the lens has no pixels");
  if (!(options.noise_sd >= 0)) return core::invalid("scene camera", "the noise must not be negative");
  core::LabelSurfaceOptions mesh_options;
  mesh_options.triangle_budget = options.triangle_budget;
  const auto surface = core::label_surface(phantom.labels, PhantomLabel::liver, mesh_options);
  if (!surface) return surface.error();
  SceneCamera c;
  c.lens_ = lens;
  c.rng_.seed(options.seed);
  if (options.noise_sd > 0) {
    std::normal_distribution<float> noise(0, static_cast<float>(options.noise_sd));
    c.noise_.resize(std::size_t{1} << 20);
    for (float& n : c.noise_) n = noise(c.rng_);
  }
  // Where each lens pixel's ray goes, undistorted; the pinhole wide enough for all of them.
  std::vector<Eigen::Vector2d> rays(std::size_t{lens.width} * lens.height);
  std::vector<bool> reached(rays.size());
  Eigen::Vector2d reach = Eigen::Vector2d::Zero();  // the widest ray's |x| and |y| (normalised)
  for (std::uint32_t v = 0; v < lens.height; ++v)
    for (std::uint32_t u = 0; u < lens.width; ++u) {
      const std::size_t i = std::size_t{v} * lens.width + u;
      const auto undistorted = lens.undistort(lens.from_pixel(Eigen::Vector2d(u, v)));
      reached[i] = undistorted.has_value();
      if (!undistorted) continue;
      rays[i] = *undistorted;
      reach = reach.cwiseMax(rays[i].cwiseAbs());
    }
  c.pinhole_.fx = lens.fx;
  c.pinhole_.fy = lens.fy;
  c.pinhole_.skew = lens.skew;
  // As wide and as high as the field (a 4:3 lens' field is not square), centred, (4.5).
  const auto extent = [](double half_pixels) {
    return std::min<std::uint32_t>(static_cast<std::uint32_t>(std::ceil(2 * half_pixels)) + 4, 4096);
  };
  c.pinhole_.width = extent(lens.fx * reach.x() + std::abs(lens.skew) * reach.y());
  c.pinhole_.height = extent(lens.fy * reach.y());
  c.pinhole_.cx = (c.pinhole_.width - 1) / 2.0;
  c.pinhole_.cy = (c.pinhole_.height - 1) / 2.0;
  std::vector<float> map(2 * rays.size(), -1.0f);
  for (std::size_t i = 0; i < rays.size(); ++i) {
    if (!reached[i]) continue;
    const Eigen::Vector2d p = c.pinhole_.to_pixel(rays[i]);  // (4.5) without distortion
    map[2 * i] = static_cast<float>((p.x() + 0.5) / c.pinhole_.width);
    map[2 * i + 1] =
        static_cast<float>((c.pinhole_.height - 0.5 - p.y()) / c.pinhole_.height);  // texel row 0 at the bottom
  }
  auto wide = pinhole_target(c.pinhole_, render::ColourFormat::rgba8);
  auto image = render::RenderTarget::create(lens.width, lens.height, render::ColourFormat::rgba32f);
  if (!wide) return wide.error();
  if (!image) return image.error();
  c.wide_.emplace(std::move(wide.value()));
  c.image_.emplace(std::move(image.value()));
  c.map_ = render::make_texture(GL_TEXTURE_2D);
  glBindTexture(GL_TEXTURE_2D, c.map_.name());
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_RG32F, static_cast<GLsizei>(lens.width), static_cast<GLsizei>(lens.height));
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, static_cast<GLsizei>(lens.width), static_cast<GLsizei>(lens.height), GL_RG,
                  GL_FLOAT, map.data());
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);

  c.mesh_ = render::upload_mesh(surface.value().mesh);

  auto surface_program = render::make_program("scene camera surfaces", render::mesh_vertex, surface_fragment.c_str());
  if (!surface_program) return surface_program.error();
  c.surface_program_ = std::move(surface_program.value());
  auto distort = render::make_program("scene camera lens", render::full_screen_vertex, distort_fragment);
  if (!distort) return distort.error();
  c.distort_program_ = std::move(distort.value());
  glUseProgram(c.distort_program_.name());
  glUniform1i(glGetUniformLocation(c.distort_program_.name(), "image"), 0);
  glUniform1i(glGetUniformLocation(c.distort_program_.name(), "map"), 1);
  glUniform1f(glGetUniformLocation(c.distort_program_.name(), "height"), static_cast<float>(lens.height));
  if (const GLenum e = glGetError(); e != GL_NO_ERROR)
    return core::invalid("scene camera", "GL setup failed (GL error " + std::to_string(e) + ")");
  return c;
}

const std::vector<float>& SceneCamera::draw(const core::Pose& T_camera_ct, bool positions) {
  GLint bound = 0, viewport[4];
  glGetIntegerv(GL_FRAMEBUFFER_BINDING, &bound);
  glGetIntegerv(GL_VIEWPORT, viewport);
  // 1. The pinhole image: the picture in 8 bits, the CT points in floats.
  const render::RenderTarget& wide = positions ? *wide_points_ : *wide_;
  wide.bind();
  const Eigen::Vector4f background = positions ? Eigen::Vector4f::Zero() : wall;
  glClearColor(background[0], background[1], background[2], background[3]);
  glClearDepthf(1);
  glDepthMask(GL_TRUE);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_BLEND);
  const GLuint p = surface_program_.name();
  glUseProgram(p);
  const Eigen::Matrix4f to_clip =
      render::gl_ct_to_clip(pinhole_, T_camera_ct, render::overlay_near_mm, render::overlay_far_mm).cast<float>();
  const Eigen::Matrix4f to_camera = T_camera_ct.matrix().cast<float>();
  glUniformMatrix4fv(glGetUniformLocation(p, "ct_to_clip"), 1, GL_FALSE, to_clip.data());
  glUniformMatrix4fv(glGetUniformLocation(p, "ct_to_camera"), 1, GL_FALSE, to_camera.data());
  glUniform1i(glGetUniformLocation(p, "positions"), positions);
  render::draw_mesh(mesh_);
  glDisable(GL_DEPTH_TEST);
  // 2. Through the lens.
  image_->bind();
  const GLuint d = distort_program_.name();
  glUseProgram(d);
  glUniform4f(glGetUniformLocation(d, "background"), background[0], background[1], background[2], background[3]);
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D, map_.name());
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, wide.colour_texture());
  glDrawArrays(GL_TRIANGLES, 0, 3);
  image_->read_rgba32f(rgba_);
  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(bound));
  glViewport(viewport[0], viewport[1], viewport[2], viewport[3]);
  return rgba_;
}

const std::vector<std::uint8_t>& SceneCamera::render_rgb(const core::Pose& T_camera_ct) {
  const std::vector<float>& rgba = draw(T_camera_ct, false);
  rgb_.resize(rgba.size() / 4 * 3);
  // Each frame reads the noise table from a seeded random start (drawing 1.3 million fresh
  // deviates a frame took longer than the rendering).
  const std::size_t mask = noise_.size() - 1, start = noise_.empty() ? 0 : rng_() & mask;
  for (std::size_t i = 0, j = 0; i < rgba.size() / 4; ++i)
    for (std::size_t k = 0; k < 3; ++k, ++j) {
      const float level = 255 * rgba[4 * i + k] + (noise_.empty() ? 0.0f : noise_[(start + j) & mask]);
      rgb_[3 * i + k] = to_byte(level);
    }
  return rgb_;
}

core::Result<std::vector<float>> SceneCamera::render_surface_points(const core::Pose& T_camera_ct) {
  if (!wide_points_) {  // made on the first call: the unit's feed never asks
    auto target = pinhole_target(pinhole_, render::ColourFormat::rgba32f);
    if (!target) return target.error();
    wide_points_.emplace(std::move(target.value()));
  }
  std::vector<float> points = draw(T_camera_ct, true);  // a copy: the test's to keep
  for (std::size_t i = 3; i < points.size(); i += 4)
    if (points[i] != 1.0f) points[i - 3] = points[i - 2] = points[i - 1] = points[i] = 0;  // straddles the outline
  return points;
}

SceneCameraFeed scene_camera_feed(const LiverPhantom& phantom, const core::CameraModel& lens,
                                  std::function<core::Pose(std::int64_t t_ns)> T_camera_ct_at,
                                  const SceneCameraOptions& options) {
  struct State {
    std::unique_ptr<render::EglContext> context;
    std::optional<SceneCamera> camera;
    ~State() {  // the camera's GL objects are the context's: deleted with it current
      const render::CurrentContextRestorer restore;
      if (context && context->make_current()) camera.reset();
    }
  };
  auto state = std::make_shared<State>();
  auto error = std::make_shared<std::string>();
  FramePainter painter = [state, error, &phantom, lens, at = std::move(T_camera_ct_at), options](
                             std::span<std::uint8_t> image, const v4l2_pix_format& fmt, std::uint32_t,
                             std::int64_t t_ns) -> std::size_t {
    std::fill(image.begin(), image.end(), std::uint8_t{0});
    if (!error->empty()) return image.size();
    const render::CurrentContextRestorer restore;  // the driver may call from a thread with a context of its own
    if (fmt.width != lens.width || fmt.height != lens.height) {
      *error = "scene camera: the card sends " + std::to_string(fmt.width) + "x" + std::to_string(fmt.height) +
               ", the lens is " + std::to_string(lens.width) + "x" + std::to_string(lens.height);
      return image.size();
    }
    if (!state->context) {
      auto context = render::EglContext::create_headless();
      if (!context) {
        *error = "scene camera: " + context.error().message;
        return image.size();
      }
      state->context = std::move(context.value());
      auto camera = SceneCamera::create(phantom, lens, options);
      if (!camera) {
        *error = camera.error().message;
        return image.size();
      }
      state->camera.emplace(std::move(camera.value()));
    }
    state->context->make_current();
    return encode_rgb(state->camera->render_rgb(at(t_ns)), fmt, image);
  };
  return {std::move(painter), error};
}

}  // namespace lapnav::sim
