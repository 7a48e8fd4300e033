#pragma once
// The transfer function on the GPU, shared by the ray caster and the 2D slicer: an RGBA32F
// texture of its entries, sampled linearly, and the GLSL that classifies a value through it.
#include <GLES3/gl3.h>

#include "lapnav/render/gl_objects.hpp"
#include "lapnav/render/volume_layer.hpp"

namespace lapnav::render::detail {

inline const char* const classify_glsl = R"(
uniform highp sampler2D transfer;
// value -> texture coordinate, one multiply-add: the first entry's centre at the window's low
// end, the last's at its high; beyond them the texture's edge clamps, so no sample pays for
// clamping the value or reading the texture's size.
uniform vec2 to_transfer;
vec4 classify(float value) {
  return texture(transfer, vec2(value * to_transfer.x + to_transfer.y, 0.5));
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
  const double n = static_cast<double>(transfer.colour_sigma.size()),
               scale = (n - 1) / (n * (transfer.high - transfer.low));
  glUniform2f(glGetUniformLocation(program, "to_transfer"), static_cast<float>(scale),
              static_cast<float>(0.5 / n - transfer.low * scale));
}

}  // namespace lapnav::render::detail
