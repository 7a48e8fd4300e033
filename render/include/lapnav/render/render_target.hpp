#pragma once
// An offscreen render target (snapshots, golden images, later the mutual-information
// registration): a framebuffer with a colour texture (8-bit RGBA, or 32-bit float RGBA for
// measurements) and a 24-bit depth buffer, read back top row first, as images are stored.
#include <cstdint>
#include <vector>

#include "lapnav/core/result.hpp"
#include "lapnav/render/gl_objects.hpp"

namespace lapnav::render {

enum class ColourFormat { rgba8, rgba32f };

class RenderTarget {
 public:
  static core::Result<RenderTarget> create(std::uint32_t width, std::uint32_t height,
                                           ColourFormat format = ColourFormat::rgba8);

  void bind() const;  // draw into it, with the viewport its size
  std::uint32_t width() const { return width_; }
  std::uint32_t height() const { return height_; }
  std::vector<std::uint8_t> read_rgba8() const;  // rgba8 targets: width * height * 4 bytes
  std::vector<std::uint8_t> read_rgb8() const;   // the same without alpha (for PNG files)
  std::vector<float> read_rgba32f() const;       // rgba32f targets: width * height * 4 floats
  // The same into `pixels`, which keeps its storage when it has the size already: a caller
  // reading every frame allocates nothing.
  void read_rgba32f(std::vector<float>& pixels) const;
  // The colour texture, for a later pass to sample (texel row 0 is the image's bottom row).
  GLuint colour_texture() const { return colour_.name(); }
  // Sampled between texels from now on: filtered bilinearly, clamped at its edges (a target is
  // made sampled at the nearest texel).
  void sample_bilinearly() const;
  GLuint framebuffer() const { return framebuffer_.name(); }  // to blit from

 private:
  RenderTarget() = default;
  std::uint32_t width_ = 0, height_ = 0;
  ColourFormat format_ = ColourFormat::rgba8;
  GlObject framebuffer_, colour_, depth_;
};

}  // namespace lapnav::render
