#include "lapnav/render/sliced_volume_layer.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <string>
#include <vector>

#include "lapnav/render/camera_projection.hpp"
#include "transfer_texture.hpp"

namespace lapnav::render {
namespace {

// The two index axes a slice across `axis` spans, in increasing order.
std::array<int, 2> in_slice(int axis) {
  return axis == 0 ? std::array{1, 2} : axis == 1 ? std::array{0, 2} : std::array{0, 1};
}

const char* const vertex_source = R"(#version 300 es
uniform int axis;
uniform float position;      // the slice's index coordinate along the axis
uniform vec2 slice_size;     // voxels along the slice's two axes
uniform mat4 index_to_clip;  // P T_camera_ct (index -> CT)
uniform mat4 index_to_ct;
out vec3 in_ct;
out vec2 uv;
void main() {
  vec2 corner = vec2(float(gl_VertexID & 1), float(gl_VertexID >> 1)) * slice_size - 0.5;  // the slice's outer edges
  vec3 ijk = axis == 0 ? vec3(position, corner)
           : axis == 1 ? vec3(corner.x, position, corner.y)
                       : vec3(corner, position);
  uv = (corner + 0.5) / slice_size;
  in_ct = (index_to_ct * vec4(ijk, 1.0)).xyz;
  gl_Position = index_to_clip * vec4(ijk, 1.0);
})";

const std::string fragment_source = std::string(R"(#version 300 es
precision highp float;
precision highp sampler2DArray;
)") + detail::classify_glsl + R"(
uniform highp sampler2DArray slices;
uniform float layer;        // S_i
uniform float next_layer;   // S_i+1
uniform float between;      // alpha of eq. 3.1
uniform float spacing_mm;   // between the slices drawn, along their normal
uniform vec3 normal_ct;
uniform vec3 camera_in_ct;
in vec3 in_ct;
in vec2 uv;
out vec4 colour;
void main() {
  float value = mix(texture(slices, vec3(uv, layer)).r, texture(slices, vec3(uv, next_layer)).r, between);  // eq. 3.1
  vec4 s = classify(value);
  float cosine = abs(dot(normalize(in_ct - camera_in_ct), normal_ct));
  float alpha = 1.0 - exp(-s.a * spacing_mm / max(cosine, 1e-3));
  colour = vec4(s.rgb * alpha, alpha);
})";

}  // namespace

core::Result<SlicedVolumeLayer> SlicedVolumeLayer::create(const core::Volume& volume, const TransferFunction& transfer,
                                                          int slices_per_voxel) {
  if (const auto why = volume.geometry.invalid()) return core::invalid("sliced volume layer", *why);
  if (transfer.colour_sigma.size() < 2 || !(transfer.high > transfer.low))
    return core::invalid("sliced volume layer", "the transfer function needs two entries or more over a window");
  if (slices_per_voxel < 1 || slices_per_voxel > 64)
    return core::invalid("sliced volume layer", "slices per voxel must be 1 to 64");
  if (!gl_has_extension("GL_OES_texture_float_linear"))
    return core::Error{core::ErrorKind::unsupported,
                       "sliced volume layer: this GL cannot filter float textures (OES_texture_float_linear)"};
  SlicedVolumeLayer layer;
  layer.geometry_ = volume.geometry;
  layer.slices_per_voxel_ = slices_per_voxel;
  const auto& g = volume.geometry;
  const std::array<std::size_t, 3> n = g.size;
  // The volume three times, a stack of slices across each axis (the thesis' storage, sec. 3.4).
  for (int a = 0; a < 3; ++a) {
    const auto [u, v] = in_slice(a);
    const auto au = static_cast<std::size_t>(a), uu = static_cast<std::size_t>(u), vv = static_cast<std::size_t>(v);
    std::vector<float> slices(g.voxel_count());
    std::size_t out = 0;
    std::array<std::size_t, 3> ijk{};
    for (ijk[au] = 0; ijk[au] < n[au]; ++ijk[au])
      for (ijk[vv] = 0; ijk[vv] < n[vv]; ++ijk[vv])
        for (ijk[uu] = 0; ijk[uu] < n[uu]; ++ijk[uu])
          slices[out++] = static_cast<float>(volume.value(g.linear(ijk[0], ijk[1], ijk[2])));
    GLint largest = 0, layers = 0;
    glGetIntegerv(GL_MAX_TEXTURE_SIZE, &largest);
    glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &layers);
    if (n[uu] > static_cast<std::size_t>(largest) || n[vv] > static_cast<std::size_t>(largest) ||
        n[au] > static_cast<std::size_t>(layers))
      return core::invalid("sliced volume layer", "the volume is beyond this GL's 2D texture arrays");
    GlObject& stack = layer.stacks_[au];
    stack = make_texture(GL_TEXTURE_2D_ARRAY);
    glBindTexture(GL_TEXTURE_2D_ARRAY, stack.name());
    glTexStorage3D(GL_TEXTURE_2D_ARRAY, 1, GL_R32F, static_cast<GLsizei>(n[uu]), static_cast<GLsizei>(n[vv]),
                   static_cast<GLsizei>(n[au]));
    glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, 0, static_cast<GLsizei>(n[uu]), static_cast<GLsizei>(n[vv]),
                    static_cast<GLsizei>(n[au]), GL_RED, GL_FLOAT, slices.data());
    for (const GLenum wrap : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T})
      glTexParameteri(GL_TEXTURE_2D_ARRAY, wrap, GL_CLAMP_TO_EDGE);
    for (const GLenum filter : {GL_TEXTURE_MIN_FILTER, GL_TEXTURE_MAG_FILTER})
      glTexParameteri(GL_TEXTURE_2D_ARRAY, filter, GL_LINEAR);
  }
  layer.transfer_ = detail::make_transfer_texture(transfer);
  auto program = make_program("2D multi-texture slicing", vertex_source, fragment_source.c_str());
  if (!program) return program.error();
  layer.program_ = std::move(program.value());
  const GLuint p = layer.program_.name();
  glUseProgram(p);
  glUniform1i(glGetUniformLocation(p, "slices"), 0);
  detail::set_transfer_uniforms(p, transfer, 1);
  const Eigen::Matrix4f to_ct = g.index_to_physical().cast<float>();
  glUniformMatrix4fv(glGetUniformLocation(p, "index_to_ct"), 1, GL_FALSE, to_ct.data());
  if (const GLenum e = glGetError(); e != GL_NO_ERROR)
    return core::Error{core::ErrorKind::unsupported,
                       "sliced volume layer: GL setup failed (GL error " + std::to_string(e) + ")"};
  return layer;
}

int SlicedVolumeLayer::axis_for(const core::Pose& T_camera_ct) const {
  const Eigen::Vector3d centre = geometry_.physical(
      (Eigen::Vector3d(static_cast<double>(geometry_.size[0]), static_cast<double>(geometry_.size[1]),
                       static_cast<double>(geometry_.size[2])) -
       Eigen::Vector3d::Ones()) /
      2);
  const Eigen::Vector3d view = centre - T_camera_ct.inverse().translation_mm;
  int best = 0;
  for (int a = 1; a < 3; ++a)
    if (std::abs(view.dot(geometry_.direction.col(a))) > std::abs(view.dot(geometry_.direction.col(best)))) best = a;
  return best;
}

void SlicedVolumeLayer::draw(const core::CameraModel& camera, const core::Pose& T_camera_ct) const {
  const int a = axis_for(T_camera_ct);
  const auto au = static_cast<std::size_t>(a);
  const auto [u, v] = in_slice(a);
  const GLuint p = program_.name();
  glUseProgram(p);
  const Eigen::Matrix4f to_clip =
      (gl_ct_to_clip(camera, T_camera_ct, overlay_near_mm, overlay_far_mm) * geometry_.index_to_physical())
          .cast<float>();
  glUniformMatrix4fv(glGetUniformLocation(p, "index_to_clip"), 1, GL_FALSE, to_clip.data());
  glUniform1i(glGetUniformLocation(p, "axis"), a);
  glUniform2f(glGetUniformLocation(p, "slice_size"), static_cast<float>(geometry_.size[static_cast<std::size_t>(u)]),
              static_cast<float>(geometry_.size[static_cast<std::size_t>(v)]));
  const Eigen::Vector3f normal = geometry_.direction.col(a).cast<float>();
  glUniform3f(glGetUniformLocation(p, "normal_ct"), normal.x(), normal.y(), normal.z());
  const Eigen::Vector3f centre = T_camera_ct.inverse().translation_mm.cast<float>();
  glUniform3f(glGetUniformLocation(p, "camera_in_ct"), centre.x(), centre.y(), centre.z());
  const int m = slices_per_voxel_;
  glUniform1f(glGetUniformLocation(p, "spacing_mm"), static_cast<float>(geometry_.spacing_mm[a] / m));
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D, transfer_.name());
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D_ARRAY, stacks_[au].name());
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  glEnable(GL_BLEND);
  glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  // Back to front: from the side away from the camera.
  const double camera_index = geometry_.index(T_camera_ct.inverse().translation_mm)[a];
  const int count = static_cast<int>(geometry_.size[au] - 1) * m + 1;
  const bool upwards = camera_index > static_cast<double>(geometry_.size[au] - 1) / 2;
  for (int step = 0; step < count; ++step) {
    const int s = upwards ? step : count - 1 - step;
    const int i = s / m;
    glUniform1f(glGetUniformLocation(p, "position"), static_cast<float>(s) / static_cast<float>(m));
    glUniform1f(glGetUniformLocation(p, "layer"), static_cast<float>(i));
    glUniform1f(glGetUniformLocation(p, "next_layer"),
                static_cast<float>(std::min<std::size_t>(static_cast<std::size_t>(i) + 1, geometry_.size[au] - 1)));
    glUniform1f(glGetUniformLocation(p, "between"), static_cast<float>(s % m) / static_cast<float>(m));
    glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);
  }
  glDisable(GL_BLEND);
}

}  // namespace lapnav::render
