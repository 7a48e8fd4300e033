#pragma once
// The transfer function on the GPU, shared by the ray caster and the 2D slicer: an RGBA32F
// texture of its entries, sampled linearly, and the GLSL that classifies a value through it.
#include <GLES3/gl3.h>

#include "lapnav/render/gl_objects.hpp"
#include "lapnav/render/volume_layer.hpp"

namespace lapnav::render::detail {

inline const char* const classify_glsl = R"(
uniform highp sampler2D transfer;
uniform vec2 window;  // the values at the transfer function's first and last entry
vec4 classify(float value) {
  float x = clamp((value - window.x) / (window.y - window.x), 0.0, 1.0);
  float n = float(textureSize(transfer, 0).x);
  return texture(transfer, vec2((x * (n - 1.0) + 0.5) / n, 0.5));
}
)";

inline GlObject make_transfer_texture(const TransferFunction& transfer) {
  GlObject t = make_texture(GL_TEXTURE_2D);
  glBindTexture(GL_TEXTURE_2D, t.name());
  const auto entries = static_cast<GLsizei>(transfer.colour_sigma.size());
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA32F, entries, 1);
  glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, entries, 1, GL_RGBA, GL_FLOAT, transfer.colour_sigma.data());
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  return t;
}

// The program (in use) reads the transfer texture from `unit`.
inline void set_transfer_uniforms(GLuint program, const TransferFunction& transfer, GLint unit) {
  glUniform1i(glGetUniformLocation(program, "transfer"), unit);
  glUniform2f(glGetUniformLocation(program, "window"), static_cast<float>(transfer.low), static_cast<float>(transfer.high));
}

}  // namespace lapnav::render::detail
