#pragma once
// The vertex shader of the layers that draw every pixel of the viewport: one triangle that
// covers it, from gl_VertexID alone (no buffers).
namespace lapnav::render::detail {

inline const char* const full_screen_vertex = R"(#version 300 es
void main() {
  vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
  gl_Position = vec4(p, 0.0, 1.0);
})";

}  // namespace lapnav::render::detail
