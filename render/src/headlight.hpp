#pragma once
// The layers' lighting: Phong's model with the light at the camera (a headlight, as an
// endoscope's), so that the half vector is the view direction:
//   colour (0.2 + 0.6 |n . l|) + 0.2 |n . l|^20,
// ambient, diffuse and a white specular highlight, both faces lit alike, never above 1 for
// colours within 0..1. A zero normal (no gradient) leaves the colour as it is.
namespace lapnav::render::detail {

inline const char* const headlight_glsl = R"(
vec3 headlight(vec3 colour, vec3 normal, vec3 towards_camera) {
  float m = length(normal);
  if (!(m > 0.0)) return colour;
  float d = abs(dot(normal / m, towards_camera));
  return colour * (0.2 + 0.6 * d) + vec3(0.2 * pow(d, 20.0));
}
)";

}  // namespace lapnav::render::detail
