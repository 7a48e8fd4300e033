#include "lapnav/render/render_target.hpp"

#include <algorithm>

#include "lapnav/core/check.hpp"

namespace lapnav::render {
namespace {

// GL's rows run bottom to top; images' top to bottom.
template <class T>
void flip_rows(std::vector<T>& pixels, std::size_t row_values) {
  const std::size_t rows = pixels.size() / row_values;
  for (std::size_t r = 0; r < rows / 2; ++r)
    std::swap_ranges(pixels.begin() + static_cast<long>(r * row_values),
                     pixels.begin() + static_cast<long>((r + 1) * row_values),
                     pixels.begin() + static_cast<long>((rows - 1 - r) * row_values));
}

}  // namespace

core::Result<RenderTarget> RenderTarget::create(std::uint32_t width, std::uint32_t height, ColourFormat format) {
  GLint largest = 0;
  glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &largest);
  if (width == 0 || height == 0 || width > static_cast<std::uint32_t>(largest) ||
      height > static_cast<std::uint32_t>(largest))
    return core::invalid("a render target of " + std::to_string(width) + " x " + std::to_string(height) +
                         " pixels is beyond this GL's " + std::to_string(largest));
  RenderTarget t;
  t.width_ = width;
  t.height_ = height;
  t.format_ = format;
  const auto w = static_cast<GLsizei>(width), h = static_cast<GLsizei>(height);
  t.colour_ = make_texture(GL_TEXTURE_2D);
  glBindTexture(GL_TEXTURE_2D, t.colour_.name());
  glTexStorage2D(GL_TEXTURE_2D, 1, format == ColourFormat::rgba8 ? GL_RGBA8 : GL_RGBA32F, w, h);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  t.depth_ = make_renderbuffer();
  glBindRenderbuffer(GL_RENDERBUFFER, t.depth_.name());
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, w, h);
  t.framebuffer_ = make_framebuffer();
  GLint bound = 0;  // making a target does not bind it: bind() does
  glGetIntegerv(GL_FRAMEBUFFER_BINDING, &bound);
  glBindFramebuffer(GL_FRAMEBUFFER, t.framebuffer_.name());
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, t.colour_.name(), 0);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, t.depth_.name());
  const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(bound));
  if (status != GL_FRAMEBUFFER_COMPLETE)
    return core::Error{core::ErrorKind::unsupported,
                       format == ColourFormat::rgba8
                           ? "this GL cannot render into an 8-bit RGBA texture"
                           : "this GL cannot render into a float RGBA texture (EXT_color_buffer_float)"};
  return t;
}

void RenderTarget::sample_bilinearly() const {
  glBindTexture(GL_TEXTURE_2D, colour_.name());
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
}

void RenderTarget::bind() const {
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_.name());
  glViewport(0, 0, static_cast<GLsizei>(width_), static_cast<GLsizei>(height_));
}

std::vector<std::uint8_t> RenderTarget::read_rgba8() const {
  LAPNAV_CHECK(format_ == ColourFormat::rgba8, "a float render target read as 8-bit");
  std::vector<std::uint8_t> pixels(std::size_t{width_} * height_ * 4);
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_.name());
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, static_cast<GLsizei>(width_), static_cast<GLsizei>(height_), GL_RGBA, GL_UNSIGNED_BYTE,
               pixels.data());
  flip_rows(pixels, std::size_t{width_} * 4);
  return pixels;
}

std::vector<std::uint8_t> RenderTarget::read_rgb8() const {
  const std::vector<std::uint8_t> rgba = read_rgba8();
  std::vector<std::uint8_t> rgb(rgba.size() / 4 * 3);
  for (std::size_t i = 0, n = rgba.size() / 4; i < n; ++i) std::copy_n(&rgba[4 * i], 3, &rgb[3 * i]);
  return rgb;
}

std::vector<float> RenderTarget::read_rgba32f() const {
  std::vector<float> pixels;
  read_rgba32f(pixels);
  return pixels;
}

void RenderTarget::read_rgba32f(std::vector<float>& pixels) const {
  LAPNAV_CHECK(format_ == ColourFormat::rgba32f, "an 8-bit render target read as float");
  pixels.resize(std::size_t{width_} * height_ * 4);
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_.name());
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glReadPixels(0, 0, static_cast<GLsizei>(width_), static_cast<GLsizei>(height_), GL_RGBA, GL_FLOAT, pixels.data());
  flip_rows(pixels, std::size_t{width_} * 4);
}

}  // namespace lapnav::render
