#include "lapnav/render/volume_image.hpp"

#include <string>

#include "lapnav/render/shader_parts.hpp"

namespace lapnav::render {
namespace {

// An overlay pixel's centre, in GL's rows from the bottom, is (x, y); in the rays' image that is
// (x, y + rows_below) / spacing, the rays' image reaching rows_below overlay rows below the
// overlay's bottom when the overlay's height is not a multiple of the spacing.
const char* const spread_fragment = R"(#version 300 es
precision highp float;
uniform highp sampler2D rays;
uniform vec2 to_texture;  // 1 / (spacing * the rays' image size)
uniform float rows_below;
out vec4 colour;
void main() {
  colour = texture(rays, vec2(gl_FragCoord.x, gl_FragCoord.y + rows_below) * to_texture);
})";

}  // namespace

core::Result<VolumeImage> VolumeImage::create(const core::CameraModel& overlay, int spacing_px) {
  if (spacing_px < 2 || spacing_px > max_spacing_px)
    return core::invalid("volume image: the rays' spacing must be 2 to " + std::to_string(max_spacing_px) +
                         " pixels, not " + std::to_string(spacing_px));
  if (overlay.width == 0 || overlay.height == 0) return core::invalid("volume image: the overlay has no pixels");
  VolumeImage v;
  v.spacing_ = spacing_px;
  v.width_ = overlay.width, v.height_ = overlay.height;
  const auto s = static_cast<std::uint32_t>(spacing_px);
  const double scale = 1.0 / spacing_px;
  // Pixel edges scale with the grid (OpenCV's pixel u spans u - 1/2 .. u + 1/2), eq. 4.5.
  v.rays_ = overlay;
  v.rays_.width = (overlay.width + s - 1) / s, v.rays_.height = (overlay.height + s - 1) / s;
  v.rays_.fx = overlay.fx * scale, v.rays_.fy = overlay.fy * scale, v.rays_.skew = overlay.skew * scale;
  v.rays_.cx = (overlay.cx + 0.5) * scale - 0.5, v.rays_.cy = (overlay.cy + 0.5) * scale - 0.5;
  auto image = RenderTarget::create(v.rays_.width, v.rays_.height);
  if (!image) return image.error();
  v.image_.emplace(std::move(image.value()));
  v.image_->sample_bilinearly();
  auto program = make_program("volume image spread", full_screen_vertex, spread_fragment);
  if (!program) return program.error();
  v.program_ = std::move(program.value());
  const GLuint p = v.program_.name();
  glUseProgram(p);
  glUniform1i(glGetUniformLocation(p, "rays"), 0);
  glUniform2f(glGetUniformLocation(p, "to_texture"), static_cast<float>(scale / v.rays_.width),
              static_cast<float>(scale / v.rays_.height));
  glUniform1f(glGetUniformLocation(p, "rows_below"), static_cast<float>(s * v.rays_.height - overlay.height));
  if (const GLenum e = glGetError(); e != GL_NO_ERROR)
    return core::Error{core::ErrorKind::unsupported,
                       "volume image: GL setup failed (GL error " + std::to_string(e) + ")"};
  return v;
}

void VolumeImage::draw(const VolumeLayer& volume, const core::Pose& T_camera_ct) const {
  GLint bound = 0, viewport[4];
  glGetIntegerv(GL_FRAMEBUFFER_BINDING, &bound);
  glGetIntegerv(GL_VIEWPORT, viewport);
  image_->bind();
  glClearColor(0, 0, 0, 0);
  glClearDepthf(1);
  glDepthMask(GL_TRUE);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glDisable(GL_BLEND);  // the rays' colour over nothing
  volume.draw(rays_, T_camera_ct);

  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(bound));
  glViewport(viewport[0], viewport[1], viewport[2], viewport[3]);
  glDisable(GL_DEPTH_TEST);
  glEnable(GL_BLEND);
  glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);  // premultiplied
  glUseProgram(program_.name());
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, image_->colour_texture());
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glDisable(GL_BLEND);
  // Each overlay pixel the depth of the ray nearest it. A target without depth ignores this.
  const auto s = static_cast<GLint>(spacing_);
  const auto w = static_cast<GLint>(rays_.width), h = static_cast<GLint>(rays_.height),
             top = static_cast<GLint>(height_);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, image_->framebuffer());
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, static_cast<GLuint>(bound));
  glBlitFramebuffer(0, 0, w, h, 0, top - s * h, s * w, top, GL_DEPTH_BUFFER_BIT, GL_NEAREST);
  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(bound));
}

}  // namespace lapnav::render
