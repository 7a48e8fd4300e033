#include "lapnav/render/volume_layer.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <string>

#include "lapnav/render/camera_projection.hpp"
#include "lapnav/render/empty_space.hpp"
#include "lapnav/render/shader_parts.hpp"
#include "transfer_texture.hpp"

namespace lapnav::render {
namespace {

// The shader for a layer's settings, constants in it (shader_header). As uniforms, the other
// modes' loops would cost every pixel and shading's six texture reads every sample: llvmpipe
// runs both sides of a branch on a uniform (docs/performance.md "Rendering").
std::string fragment_source(Compositing mode, bool shading, bool skipping) {
  return shader_header({{"MODE", static_cast<int>(mode)}, {"SHADING", shading}, {"SKIPPING", skipping}}) +
         R"(precision highp float;
precision highp sampler3D;
)" + detail::classify_glsl +
         headlight_glsl + R"(
const int mode = MODE;           // 0 emission-absorption, 1 maximum intensity, 2 isosurface
const int shading = SHADING;     // emission-absorption: shade each sample by its gradient
const int skipping = SKIPPING;   // emission-absorption: leap over the blocks that are clear
uniform highp sampler3D volume;
uniform mat3 ct_from_camera;     // R_ct_camera
uniform vec3 camera_in_ct;       // the camera centre, CT mm
uniform vec4 intrinsics;         // fx, fy, cx, cy
uniform float skew;
uniform float image_height;
uniform mat4 ct_to_texture;      // CT mm to 3D texture coordinates (voxel centres at (i + 1/2) / n)
uniform float step_mm;
uniform float termination;
uniform float iso_value;
uniform int hit_positions;       // isosurface: write the surface point (CT mm) instead of its shade
uniform vec3 box_low, box_high;  // the part of the volume drawn, texture coordinates (clipping)
uniform highp usampler3D block_distance;  // per block and octant: how far onwards all is clear (empty_space.hpp)
uniform vec3 block_size;         // a block's extent, texture coordinates
uniform mat4 ct_to_clip;         // for the depth the later layers test against
out vec4 colour;

// The window depth of the point t mm along the pixel's ray.
float window_depth(vec3 camera, vec3 d, float t) {
  vec4 c = ct_to_clip * vec4(camera + t * d, 1.0);
  return clamp(0.5 * c.z / c.w + 0.5, 0.0, 1.0);
}

// The value's gradient in CT coordinates: central differences in the texture, through the
// transpose of CT -> texture's linear part (a gradient transforms as a covector).
vec3 gradient(vec3 p) {
  vec3 h = 1.0 / vec3(textureSize(volume, 0));
  vec3 g = vec3(texture(volume, p + vec3(h.x, 0.0, 0.0)).r - texture(volume, p - vec3(h.x, 0.0, 0.0)).r,
                texture(volume, p + vec3(0.0, h.y, 0.0)).r - texture(volume, p - vec3(0.0, h.y, 0.0)).r,
                texture(volume, p + vec3(0.0, 0.0, h.z)).r - texture(volume, p - vec3(0.0, 0.0, h.z)).r) / (2.0 * h);
  return transpose(mat3(ct_to_texture)) * g;
}



void main() {
  // The pixel's ray (eq. 4.5 inverted, no distortion: the corrected image's pinhole).
  float u = gl_FragCoord.x - 0.5, v = image_height - gl_FragCoord.y - 0.5;
  float yc = (v - intrinsics.w) / intrinsics.y;
  float xc = (u - intrinsics.z - skew * yc) / intrinsics.x;
  vec3 d = normalize(ct_from_camera * vec3(xc, yc, 1.0));
  vec3 o = (ct_to_texture * vec4(camera_in_ct, 1.0)).xyz;
  vec3 dt = (ct_to_texture * vec4(d, 0.0)).xyz;  // texture units per mm along the ray
  dt = mix(dt, vec3(1e-20), lessThan(abs(dt), vec3(1e-20)));
  vec3 per_dt = 1.0 / dt;
  int octant_x = dt.x > 0.0 ? 1 : 0, octant_yz = (dt.y > 0.0 ? 1 : 0) + (dt.z > 0.0 ? 2 : 0);  // empty_space.hpp
  vec3 a = (box_low - o) * per_dt, b = (box_high - o) * per_dt;
  vec3 near = min(a, b), far = max(a, b);
  float enter = max(max(near.x, near.y), max(near.z, 0.0));
  float leave = min(min(far.x, far.y), far.z);
  colour = vec4(0.0);
  gl_FragDepth = 1.0;  // nothing: as far as can be
  if (!(leave > enter)) return;
  if (mode == 1) {
    float m = -3.4e38;
    for (float t = enter; t < leave; t += step_mm)
      m = max(m, texture(volume, o + (t + 0.5 * min(step_mm, leave - t)) * dt).r);
    vec4 c = classify(m);
    if (c.a > 0.0) colour = vec4(c.rgb, 1.0);
    return;
  }
  if (mode == 2) {
    // The first crossing of the iso value, found between two samples by bisection.
    float before = texture(volume, o + enter * dt).r;
    for (float t = enter + step_mm; t < leave + step_mm; t += step_mm) {
      float t1 = min(t, leave), now = texture(volume, o + t1 * dt).r;
      if ((before < iso_value) != (now < iso_value)) {
        float lo = t1 - step_mm, hi = t1;
        for (int i = 0; i < 12; ++i) {
          float mid = 0.5 * (lo + hi);
          if ((texture(volume, o + mid * dt).r < iso_value) == (before < iso_value)) lo = mid; else hi = mid;
        }
        float hit = 0.5 * (lo + hi);
        gl_FragDepth = window_depth(camera_in_ct, d, hit);
        vec3 c = headlight(classify(iso_value).rgb, gradient(o + hit * dt), -d);
        colour = hit_positions == 1 ? vec4(camera_in_ct + hit * d, 1.0) : vec4(c, 1.0);
        return;
      }
      before = now;
    }
    return;
  }
  // Leaping's arithmetic, in blocks: the ray is at ob + t db, and leaves the n^3 blocks onwards
  // from block b along axis a by face b + n going up a, b + 1 - n going down: b + 1/2 +
  // (n - 1/2) sign(db), at t = that less ob, over db: two multiply-adds an axis, fewer than in
  // texture coordinates, where the samples are.
  vec3 ob = o / block_size, db = dt / block_size, per_db = 1.0 / db;
  vec3 exit_base = (0.5 - ob) * per_db, exit_per_n = abs(per_db);
  float per_step = 1.0 / step_mm;
  vec3 c = vec3(0.0);
  float opacity = 0.0, half_way = -1.0;
  for (float t = enter; t < leave; t += step_mm) {
    float length = min(step_mm, leave - t);
    vec3 p = o + (t + 0.5 * length) * dt;
    if (skipping == 1) {
      // Empty-space leaping: a sample in a block with n blocks onwards along the ray's octant
      // clear adds nothing, nor do the samples after it up to where the ray leaves those n^3
      // blocks, so the ray goes on from the first sample of the same lattice beyond: the image
      // is the one without skipping. Leaps have their own loop, so that a leap does not pay for a
      // sample as well.
      for (;;) {
        vec3 block = floor(ob + (t + 0.5 * length) * db);
        ivec3 texel = ivec3(2 * int(block.x) + octant_x, int(block.y), int(block.z));
        float n = float(texelFetch(block_distance, texel, 0)[octant_yz]);
        if (n == 0.0) break;
        vec3 leaves = block * per_db + exit_base + (n - 0.5) * exit_per_n;  // the far faces' t
        float exit = min(min(leaves.x, leaves.y), leaves.z);
        // Step k's sample is at enter + (k + 1/2) step: on to the first at or beyond the exit.
        t = max(t + step_mm, enter + ceil((exit - enter) * per_step - 0.5) * step_mm);
        if (t >= leave) break;
        length = min(step_mm, leave - t);
      }
      if (t >= leave) break;
      p = o + (t + 0.5 * length) * dt;
    }
    vec4 s = classify(texture(volume, p).r);
    float alpha = 1.0 - exp(-s.a * length);
    if (shading == 1 && alpha > 0.0) s.rgb = headlight(s.rgb, gradient(p), -d);
    c += (1.0 - opacity) * alpha * s.rgb;
    float before = opacity;
    opacity += (1.0 - opacity) * alpha;
    if (before < 0.5 && opacity >= 0.5) half_way = t + 0.5 * length;
    if (opacity >= termination) break;
  }
  if (half_way >= 0.0) gl_FragDepth = window_depth(camera_in_ct, d, half_way);
  colour = vec4(c, opacity);
})";
}

}  // namespace

core::Result<VolumeLayer> VolumeLayer::create(const core::Volume& volume, const TransferFunction& transfer,
                                              const VolumeLayerOptions& options) {
  if (const auto why = volume.geometry.invalid()) return core::invalid("volume layer", *why);
  if (transfer.colour_sigma.size() < 2 || !(transfer.high > transfer.low))
    return core::invalid("volume layer", "the transfer function needs two entries or more over a window");
  if (!(options.step_mm > 0) || !(options.termination > 0 && options.termination <= 1))
    return core::invalid("volume layer", "the step must be positive and the termination opacity in (0, 1]");
  if (!(options.block_mm >= 0)) return core::invalid("volume layer", "the skipping blocks' size must not be negative");
  if (options.clip)
    for (std::size_t a = 0; a < 3; ++a)
      if (options.clip->first[a] > options.clip->last[a] || options.clip->last[a] >= volume.geometry.size[a])
        return core::invalid("volume layer", "the clip box must lie within the volume's voxels");
  if (!gl_has_extension("GL_OES_texture_float_linear"))
    return core::Error{core::ErrorKind::unsupported,
                       "volume layer: this GL cannot filter float textures (OES_texture_float_linear)"};
  GLint largest = 0;
  glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &largest);
  const auto& size = volume.geometry.size;
  for (const std::size_t n : size)
    if (n > static_cast<std::size_t>(largest))
      return core::invalid("volume layer", "a volume of " + std::to_string(n) +
                                               " voxels along an axis is beyond this GL's " + std::to_string(largest));

  VolumeLayer layer;
  layer.geometry_ = volume.geometry;
  layer.options_ = options;
  std::vector<float> values(volume.geometry.voxel_count());
  for (std::size_t i = 0; i < values.size(); ++i)
    values[i] = static_cast<float>(volume.value(i));  // 16-bit values stay exact
  layer.volume_ = make_texture(GL_TEXTURE_3D);
  glBindTexture(GL_TEXTURE_3D, layer.volume_.name());
  glTexStorage3D(GL_TEXTURE_3D, 1, GL_R32F, static_cast<GLsizei>(size[0]), static_cast<GLsizei>(size[1]),
                 static_cast<GLsizei>(size[2]));
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTexSubImage3D(GL_TEXTURE_3D, 0, 0, 0, 0, static_cast<GLsizei>(size[0]), static_cast<GLsizei>(size[1]),
                  static_cast<GLsizei>(size[2]), GL_RED, GL_FLOAT, values.data());
  for (const GLenum wrap : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
    glTexParameteri(GL_TEXTURE_3D, wrap, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);

  layer.transfer_ = detail::make_transfer_texture(transfer);

  // Empty-space skipping's blocks' distances, per octant (an RGBA8UI texture, empty_space.hpp).
  const bool skipping = options.compositing == Compositing::emission_absorption && options.block_mm > 0;
  const BlockVoxels b = block_voxels_along(volume.geometry, options.block_mm);
  if (skipping) {
    const BlockCounts blocks = block_counts(volume.geometry, b);
    if (const std::size_t across = 2 * blocks[0]; across > static_cast<std::size_t>(largest))
      return core::invalid("volume layer", "blocks of " + std::to_string(b[0]) +
                                               " voxels along i make a distance map " + std::to_string(across) +
                                               " texels across, beyond this GL's " + std::to_string(largest) +
                                               ": take larger blocks");
    const OctantDistances distance = octant_distances(block_occupancy(values, volume.geometry, transfer, b), blocks);
    const auto w = static_cast<GLsizei>(2 * distance.size[0]), h = static_cast<GLsizei>(distance.size[1]),
               d = static_cast<GLsizei>(distance.size[2]);
    layer.block_distance_ = make_texture(GL_TEXTURE_3D);
    glBindTexture(GL_TEXTURE_3D, layer.block_distance_.name());
    glTexStorage3D(GL_TEXTURE_3D, 1, GL_RGBA8UI, w, h, d);
    glTexSubImage3D(GL_TEXTURE_3D, 0, 0, 0, 0, w, h, d, GL_RGBA_INTEGER, GL_UNSIGNED_BYTE, distance.texels.data());
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  }

  auto program = make_program("volume ray casting", full_screen_vertex,
                              fragment_source(options.compositing, options.shading, skipping).c_str());
  if (!program) return program.error();
  layer.program_ = std::move(program.value());
  const GLuint p = layer.program_.name();
  glUseProgram(p);
  glUniform1i(glGetUniformLocation(p, "volume"), 0);
  detail::set_transfer_uniforms(p, transfer, 1);
  glUniform1f(glGetUniformLocation(p, "step_mm"), static_cast<float>(options.step_mm));
  glUniform1f(glGetUniformLocation(p, "termination"), static_cast<float>(options.termination));
  glUniform1f(glGetUniformLocation(p, "iso_value"), static_cast<float>(options.iso_value));
  glUniform1i(glGetUniformLocation(p, "block_distance"), 2);
  glUniform3f(glGetUniformLocation(p, "block_size"), static_cast<float>(b[0]) / static_cast<float>(size[0]),
              static_cast<float>(b[1]) / static_cast<float>(size[1]),
              static_cast<float>(b[2]) / static_cast<float>(size[2]));
  // The clip box in texture coordinates: from the first voxel's low face to the last's high one.
  Eigen::Vector3f low = Eigen::Vector3f::Zero(), high = Eigen::Vector3f::Ones();
  if (options.clip)
    for (std::size_t a = 0; a < 3; ++a) {
      low[static_cast<int>(a)] = static_cast<float>(options.clip->first[a]) / static_cast<float>(size[a]);
      high[static_cast<int>(a)] = static_cast<float>(options.clip->last[a] + 1) / static_cast<float>(size[a]);
    }
  glUniform3f(glGetUniformLocation(p, "box_low"), low.x(), low.y(), low.z());
  glUniform3f(glGetUniformLocation(p, "box_high"), high.x(), high.y(), high.z());
  // CT mm -> index (the geometry's inverse) -> texture coordinates.
  Eigen::Matrix4d to_texture = Eigen::Matrix4d::Identity();
  for (int a = 0; a < 3; ++a) {
    to_texture(a, a) = 1.0 / static_cast<double>(size[static_cast<std::size_t>(a)]);
    to_texture(a, 3) = 0.5 / static_cast<double>(size[static_cast<std::size_t>(a)]);
  }
  const Eigen::Matrix4f m = (to_texture * volume.geometry.index_to_physical().inverse()).cast<float>();
  glUniformMatrix4fv(glGetUniformLocation(p, "ct_to_texture"), 1, GL_FALSE, m.data());
  if (const GLenum e = glGetError(); e != GL_NO_ERROR)
    return core::Error{core::ErrorKind::unsupported,
                       "volume layer: GL setup failed (GL error " + std::to_string(e) + ")"};
  return layer;
}

void VolumeLayer::draw(const core::CameraModel& camera, const core::Pose& T_camera_ct) const {
  draw(camera, T_camera_ct, false);
}

void VolumeLayer::draw_hit_positions(const core::CameraModel& camera, const core::Pose& T_camera_ct) const {
  draw(camera, T_camera_ct, true);
}

void VolumeLayer::draw(const core::CameraModel& camera, const core::Pose& T_camera_ct, bool hit_positions) const {
  const GLuint p = program_.name();
  glUseProgram(p);
  glUniform1i(glGetUniformLocation(p, "hit_positions"), hit_positions);
  const core::Pose T_ct_camera = T_camera_ct.inverse();
  const Eigen::Matrix3f r = T_ct_camera.rotation.toRotationMatrix().cast<float>();
  glUniformMatrix3fv(glGetUniformLocation(p, "ct_from_camera"), 1, GL_FALSE, r.data());
  const Eigen::Vector3f centre = T_ct_camera.translation_mm.cast<float>();
  glUniform3f(glGetUniformLocation(p, "camera_in_ct"), centre.x(), centre.y(), centre.z());
  glUniform4f(glGetUniformLocation(p, "intrinsics"), static_cast<float>(camera.fx), static_cast<float>(camera.fy),
              static_cast<float>(camera.cx), static_cast<float>(camera.cy));
  glUniform1f(glGetUniformLocation(p, "skew"), static_cast<float>(camera.skew));
  glUniform1f(glGetUniformLocation(p, "image_height"), static_cast<float>(camera.height));
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_3D, volume_.name());
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D, transfer_.name());
  glActiveTexture(GL_TEXTURE2);
  glBindTexture(GL_TEXTURE_3D, block_distance_.name());
  glActiveTexture(GL_TEXTURE0);
  const Eigen::Matrix4f to_clip = gl_ct_to_clip(camera, T_camera_ct, overlay_near_mm, overlay_far_mm).cast<float>();
  glUniformMatrix4fv(glGetUniformLocation(p, "ct_to_clip"), 1, GL_FALSE, to_clip.data());
  // The depth each pixel's ray gives, for a target with a depth buffer (written whatever was there).
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_ALWAYS);
  glDepthMask(GL_TRUE);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glDisable(GL_DEPTH_TEST);
}

}  // namespace lapnav::render
