#pragma once
// The HUD: what the surgeon must know about the overlay, drawn over it in text (FreeType,
// Debian's libfreetype, with a TrueType font such as DejaVu Sans Mono from fonts-dejavu-core):
//   a status line along the bottom: tracking state, pose age, FRE, frame rate and latency;
//   a banner across the top, white on red, whenever the overlay is hidden, saying why;
//   a warning under it (or at the top), black on amber, while one is given (a noisy field).
// Both wrap between words to the target's width, so that no reason is ever cut off.
// The printable ASCII glyphs are rasterised once into an 8-bit atlas with one white texel for
// the banner's box; a frame's text is one buffer of quads and one draw. Characters outside
// printable ASCII are drawn as '?'.
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "lapnav/core/result.hpp"
#include "lapnav/render/gl_objects.hpp"

namespace lapnav::render {

// What the HUD shows. A number that is not known is NaN and shows as "--".
struct HudState {
  std::string tracking = "no tracker";  // the camera sensor's state, in words
  double pose_age_ms = std::numeric_limits<double>::quiet_NaN();
  double fre_mm = std::numeric_limits<double>::quiet_NaN();
  double frames_per_second = std::numeric_limits<double>::quiet_NaN();
  double latency_ms = std::numeric_limits<double>::quiet_NaN();
  std::string tip_nearest;  // the structure nearest the instrument's tip; empty: no tool field
  double tip_distance_mm = std::numeric_limits<double>::quiet_NaN();
  bool overlay_shown = false;
  std::string hidden_because;  // when the overlay is hidden; empty: "overlay hidden"
  std::string warning;         // shown or not: what the surgeon should know; empty: none
};

// The HUD's two texts, as drawn: the status line (its fields, two spaces apart, at most
// kHudFields), and the banner (empty when the overlay shows).
inline constexpr std::size_t kHudFields = 6;
std::vector<std::string> hud_status_fields(const HudState& state);
std::string hud_status_line(const HudState& state);
std::string hud_banner(const HudState& state);
std::string hud_warning(const HudState& state);  // empty when there is none

struct HudFont {
  std::string path = "/usr/share/fonts/truetype/dejavu/DejaVuSansMono.ttf";
  int pixel_height = 18;
};

// A laid-out string: where each glyph's box goes (pixels, y down from the top left) and the
// pen's advance, for tests and for centring.
struct TextBox {
  double left = 0, top = 0, right = 0, bottom = 0;  // the union of the glyphs' bitmaps
  double advance = 0;                               // the pen's travel
};

class HudLayer {
 public:
  // For a target of width x height; the font file is read here.
  static core::Result<HudLayer> create(const HudFont& font, std::uint32_t width, std::uint32_t height);

  // Draws the status line and, when the overlay is hidden, the banner, over the bound target.
  // A frame's drawing allocates nothing (the texts and vertices go into the layer's own
  // buffers, reserved here), so one thread draws with a layer at a time.
  void draw(const HudState& state) const;
  // Draws one string with its pen starting at (x, baseline y), pixels from the top left.
  void draw_text(const std::string& text, double x, double baseline_y, const Eigen::Vector4f& colour) const;
  // Flat shapes in pixels from the top left corner, pixel (x, y) covering [x, x + 1) x [y, y + 1)
  // (the tools' axes and tips): a line `width` pixels wide with square ends, a disc.
  void draw_line(const Eigen::Vector2d& from, const Eigen::Vector2d& to, double width,
                 const Eigen::Vector4f& colour) const;
  void draw_disc(const Eigen::Vector2d& centre, double radius, const Eigen::Vector4f& colour) const;
  TextBox measure(const std::string& text) const;  // the pen starting at (0, 0)
  // The text in lines no wider than `width` pixels, broken between words (a word wider than
  // that stands alone on its line); or pieces joined by `separator`, broken between pieces.
  std::vector<std::string> wrap(const std::string& text, double width) const;
  std::vector<std::string> wrap(const std::vector<std::string>& pieces, const std::string& separator,
                                double width) const;
  int line_height() const { return line_height_; }

 private:
  HudLayer() = default;
  struct Glyph {
    int width = 0, height = 0, left = 0, top = 0;  // the bitmap and its offset from the pen (top: up)
    int atlas_x = 0, atlas_y = 0;
    double advance = 0;
  };
  const Glyph& glyph(char c) const;
  void append_quad(std::vector<float>& quads, double x0, double y0, double x1, double y1, double u0, double v0,
                   double u1, double v1) const;
  void append_text(std::vector<float>& quads, const std::string& text, double x, double baseline_y) const;
  void append_flat_triangle(std::vector<float>& triangles, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                            const Eigen::Vector2d& c) const;
  void flush(const std::vector<float>& quads, const Eigen::Vector4f& colour) const;
  // wrap() into `lines`, whose strings are reused (more are added only when needed): the count.
  std::size_t wrap_into(std::span<const std::string_view> pieces, std::string_view separator, double width,
                        std::vector<std::string>& lines) const;
  std::size_t wrap_words_into(std::string_view text, double width, std::vector<std::string>& lines) const;

  std::array<Glyph, 95> glyphs_{};  // ' ' .. '~'
  int atlas_width_ = 0, atlas_height_ = 0, line_height_ = 0, ascender_ = 0;
  std::uint32_t width_ = 0, height_ = 0;
  GlObject atlas_, quads_, program_;
  // A frame's scratch, kept so that drawing allocates nothing.
  mutable std::array<std::string, kHudFields> fields_;
  mutable std::vector<std::string_view> field_views_, words_;
  mutable std::vector<std::string> lines_;
  mutable std::string longer_, banner_, warning_;
  mutable std::vector<float> boxes_, vertices_;
};

}  // namespace lapnav::render
