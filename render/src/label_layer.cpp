#include "lapnav/render/label_layer.hpp"

#include <numeric>
#include <string>

#include "lapnav/core/check.hpp"
#include "lapnav/render/camera_projection.hpp"
#include "lapnav/render/shader_parts.hpp"

namespace lapnav::render {
namespace {

const std::string surface_fragment = std::string(R"(#version 300 es
precision highp float;)") + headlight_glsl +
                                     R"(
uniform vec3 colour;
uniform float opacity;
in vec3 in_camera;
in vec3 camera_normal;
layout(location = 0) out vec4 accumulation;  // rgb: sum of c alpha w; alpha: the revealage, by blending
layout(location = 1) out vec4 weights;       // red: sum of alpha w
void main() {
  vec3 lit = headlight(colour, camera_normal, normalize(-in_camera));
  float w = opacity * clamp(0.03 / (1e-5 + pow(in_camera.z / 2000.0, 4.0)), 1e-2, 3e3);
  accumulation = vec4(lit * opacity * w, opacity);
  weights = vec4(opacity * w);
})";

const char* const composite_fragment = R"(#version 300 es
precision highp float;
uniform highp sampler2D accumulation;
uniform highp sampler2D weights;
uniform vec4 viewport;  // x, y, width, height
out vec4 colour;
void main() {
  vec2 t = (gl_FragCoord.xy - viewport.xy) / viewport.zw;
  vec4 a = texture(accumulation, t);
  float w = texture(weights, t).r;
  float alpha = 1.0 - a.a;
  colour = w > 0.0 ? vec4(a.rgb / w * alpha, alpha) : vec4(0.0);
})";

GlObject half_float_texture(std::uint32_t width, std::uint32_t height, GLenum format) {
  GlObject t = make_texture(GL_TEXTURE_2D);
  glBindTexture(GL_TEXTURE_2D, t.name());
  glTexStorage2D(GL_TEXTURE_2D, 1, format, static_cast<GLsizei>(width), static_cast<GLsizei>(height));
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  return t;
}

}  // namespace

core::Result<LabelLayer> LabelLayer::create(std::span<const LabelMesh> meshes, std::uint32_t width,
                                            std::uint32_t height) {
  if (width == 0 || height == 0) return core::invalid("label layer", "the target has no pixels");
  if (!gl_has_extension("GL_EXT_color_buffer_half_float") && !gl_has_extension("GL_EXT_color_buffer_float"))
    return core::Error{core::ErrorKind::unsupported,
                       "label layer: this GL cannot draw into half-float targets (EXT_color_buffer_half_float)"};
  LabelLayer layer;
  layer.width_ = width;
  layer.height_ = height;
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    const LabelMesh& m = meshes[i];
    const std::string which = "mesh " + std::to_string(i);
    if (m.mesh.normals.size() != m.mesh.positions_mm.size() || m.mesh.indices.size() % 3 != 0)
      return core::invalid("label layer", which + " needs one normal per vertex and three indices per triangle");
    for (const std::uint32_t index : m.mesh.indices)
      if (index >= m.mesh.positions_mm.size())
        return core::invalid("label layer", which + " has an index beyond its vertices");
    if (!(m.opacity >= 0 && m.opacity <= 1) || !m.colour.allFinite() || (m.colour.array() < 0).any() ||
        (m.colour.array() > 1).any())
      return core::invalid("label layer", which + ": colour and opacity must be in 0..1");
    for (std::size_t v = 0; v < m.mesh.positions_mm.size(); ++v)
      if (!m.mesh.positions_mm[v].allFinite() || !m.mesh.normals[v].allFinite())
        return core::invalid("label layer", which + " has a non-finite vertex");
    Surface s;
    s.mesh = upload_mesh(m.mesh);
    s.colour = m.colour;
    s.opacity = m.opacity;
    layer.surfaces_.push_back(std::move(s));
  }
  layer.accumulation_ = half_float_texture(width, height, GL_RGBA16F);
  layer.weights_ = half_float_texture(width, height, GL_R16F);
  GLint bound = 0;
  glGetIntegerv(GL_FRAMEBUFFER_BINDING, &bound);
  layer.framebuffer_ = make_framebuffer();
  glBindFramebuffer(GL_FRAMEBUFFER, layer.framebuffer_.name());
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, layer.accumulation_.name(), 0);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, layer.weights_.name(), 0);
  const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(bound));
  if (status != GL_FRAMEBUFFER_COMPLETE)
    return core::Error{core::ErrorKind::unsupported,
                       "label layer: the half-float targets are incomplete (status " + std::to_string(status) + ")"};

  auto surface = make_program("label surfaces", mesh_vertex, surface_fragment.c_str());
  if (!surface) return surface.error();
  layer.surface_program_ = std::move(surface.value());
  auto composite = make_program("label composite", full_screen_vertex, composite_fragment);
  if (!composite) return composite.error();
  layer.composite_program_ = std::move(composite.value());
  glUseProgram(layer.composite_program_.name());
  glUniform1i(glGetUniformLocation(layer.composite_program_.name(), "accumulation"), 0);
  glUniform1i(glGetUniformLocation(layer.composite_program_.name(), "weights"), 1);
  if (const GLenum e = glGetError(); e != GL_NO_ERROR)
    return core::Error{core::ErrorKind::unsupported,
                       "label layer: GL setup failed (GL error " + std::to_string(e) + ")"};
  layer.listed_order_.resize(layer.surfaces_.size());
  std::iota(layer.listed_order_.begin(), layer.listed_order_.end(), std::size_t{0});
  return layer;
}

std::size_t LabelLayer::triangle_count() const {
  std::size_t n = 0;
  for (const auto& s : surfaces_) n += static_cast<std::size_t>(s.mesh.index_count) / 3;
  return n;
}

void LabelLayer::draw(const core::CameraModel& camera, const core::Pose& T_camera_ct) const {
  draw(camera, T_camera_ct, listed_order_);
}

void LabelLayer::draw(const core::CameraModel& camera, const core::Pose& T_camera_ct,
                      std::span<const std::size_t> order) const {
  GLint bound = 0, viewport[4];
  glGetIntegerv(GL_FRAMEBUFFER_BINDING, &bound);
  glGetIntegerv(GL_VIEWPORT, viewport);

  // The caller's depth, which the volume layer wrote (or a clear left far): surfaces behind it
  // are hidden. Shared by attaching the caller's depth buffer to the sums' framebuffer.
  GLint depth_type = GL_NONE, depth_name = 0;
  if (bound != 0) {
    glGetFramebufferAttachmentParameteriv(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_FRAMEBUFFER_ATTACHMENT_OBJECT_TYPE,
                                          &depth_type);
    if (depth_type != GL_NONE)
      glGetFramebufferAttachmentParameteriv(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_FRAMEBUFFER_ATTACHMENT_OBJECT_NAME,
                                            &depth_name);
  }
  // Accumulate.
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_.name());
  if (depth_type == GL_RENDERBUFFER)
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, static_cast<GLuint>(depth_name));
  else if (depth_type == GL_TEXTURE)
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, static_cast<GLuint>(depth_name), 0);
  const bool with_depth = depth_type != GL_NONE && glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
  if (depth_type != GL_NONE && !with_depth)
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, 0);  // another size
  const GLenum targets[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
  glDrawBuffers(2, targets);
  glViewport(0, 0, static_cast<GLsizei>(width_), static_cast<GLsizei>(height_));
  const GLfloat clear_accumulation[4] = {0, 0, 0, 1}, clear_weights[4] = {0, 0, 0, 0};
  glClearBufferfv(GL_COLOR, 0, clear_accumulation);
  glClearBufferfv(GL_COLOR, 1, clear_weights);
  if (with_depth) {
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_FALSE);  // tested, not written: transparent surfaces hide nothing
  } else {
    glDisable(GL_DEPTH_TEST);
  }
  glDisable(GL_CULL_FACE);  // both faces: a closed surface seen through shows its far side
  glEnable(GL_BLEND);
  glBlendFuncSeparate(GL_ONE, GL_ONE, GL_ZERO, GL_ONE_MINUS_SRC_ALPHA);
  const GLuint p = surface_program_.name();
  glUseProgram(p);
  const Eigen::Matrix4f to_clip = gl_ct_to_clip(camera, T_camera_ct, overlay_near_mm, overlay_far_mm).cast<float>();
  const Eigen::Matrix4f to_camera = T_camera_ct.matrix().cast<float>();
  glUniformMatrix4fv(glGetUniformLocation(p, "ct_to_clip"), 1, GL_FALSE, to_clip.data());
  glUniformMatrix4fv(glGetUniformLocation(p, "ct_to_camera"), 1, GL_FALSE, to_camera.data());
  for (const std::size_t i : order) {
    LAPNAV_CHECK(i < surfaces_.size(), "a label drawn that the layer does not have");
    const Surface& s = surfaces_[i];
    glUniform3f(glGetUniformLocation(p, "colour"), s.colour.x(), s.colour.y(), s.colour.z());
    glUniform1f(glGetUniformLocation(p, "opacity"), s.opacity);
    draw_mesh(s.mesh);
  }
  if (with_depth) glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, 0);
  glDisable(GL_DEPTH_TEST);
  glDepthMask(GL_TRUE);

  // Composite over the caller's target, premultiplied.
  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(bound));
  glViewport(viewport[0], viewport[1], viewport[2], viewport[3]);
  glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  glUseProgram(composite_program_.name());
  glUniform4f(glGetUniformLocation(composite_program_.name(), "viewport"), static_cast<float>(viewport[0]),
              static_cast<float>(viewport[1]), static_cast<float>(viewport[2]), static_cast<float>(viewport[3]));
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D, weights_.name());
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, accumulation_.name());
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glDisable(GL_BLEND);
}

}  // namespace lapnav::render
