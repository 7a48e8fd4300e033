#pragma once
// GLSL shared by the layers (and by the simulator's scene camera, which draws with them).
//   full_screen_vertex  the vertex shader of a pass that draws every pixel of the viewport:
//                       one triangle that covers it, from gl_VertexID alone (no buffers);
//   mesh_vertex         the vertex shader of a triangle mesh in CT mm (mesh_buffers.hpp's
//                       attributes): clip space through ct_to_clip, and, for the fragment
//                       shader, the point in CT (in_ct) and in the camera frame (in_camera) and
//                       the normal in the camera frame (camera_normal);
//   headlight_glsl      the layers' lighting: Phong's model with the light at the camera (a
//                       headlight, as an endoscope's), so that the half vector is the view
//                       direction: colour (0.2 + 0.6 |n . l|) + 0.2 |n . l|^20, ambient, diffuse
//                       and a white specular highlight, both faces lit alike, never above 1 for
//                       colours within 0..1; a zero normal (no gradient) leaves the colour as is;
//   shader_header       "#version 300 es" and settings as constants (#define NAME value), for
//                       settings fixed when a layer is made. Not uniforms: llvmpipe shades 8
//                       pixels in step and runs both sides of a branch whichever way a uniform
//                       points, so every pixel pays for the side not taken; a constant's is
//                       compiled away.
#include <initializer_list>
#include <string>
#include <utility>

namespace lapnav::render {

inline std::string shader_header(std::initializer_list<std::pair<const char*, int>> constants) {
  std::string s = "#version 300 es\n";
  for (const auto& [name, value] : constants) s += "#define " + std::string(name) + " " + std::to_string(value) + "\n";
  return s;
}

inline const char* const full_screen_vertex = R"(#version 300 es
void main() {
  vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
  gl_Position = vec4(p, 0.0, 1.0);
})";

inline const char* const mesh_vertex = R"(#version 300 es
layout(location = 0) in vec3 position;  // CT mm
layout(location = 1) in vec3 normal;
uniform mat4 ct_to_clip;
uniform mat4 ct_to_camera;
out vec3 in_ct;
out vec3 in_camera;
out vec3 camera_normal;
void main() {
  in_ct = position;
  in_camera = (ct_to_camera * vec4(position, 1.0)).xyz;
  camera_normal = mat3(ct_to_camera) * normal;
  gl_Position = ct_to_clip * vec4(position, 1.0);
})";

inline const char* const headlight_glsl = R"(
vec3 headlight(vec3 colour, vec3 normal, vec3 towards_camera) {
  float m = length(normal);
  if (!(m > 0.0)) return colour;
  float d = abs(dot(normal / m, towards_camera));
  return colour * (0.2 + 0.6 * d) + vec3(0.2 * pow(d, 20.0));
}
)";

}  // namespace lapnav::render
