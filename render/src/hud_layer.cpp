#include "lapnav/render/hud_layer.hpp"

#include <ft2build.h>
#include FT_FREETYPE_H

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <memory>
#include <numbers>

namespace lapnav::render {
namespace {

const char* const vertex_source = R"(#version 300 es
layout(location = 0) in vec2 pixel;  // from the target's top left
layout(location = 1) in vec2 atlas;
uniform vec2 target_size;
out vec2 uv;
void main() {
  uv = atlas;
  gl_Position = vec4(2.0 * pixel.x / target_size.x - 1.0, 1.0 - 2.0 * pixel.y / target_size.y, 0.0, 1.0);
})";

const char* const fragment_source = R"(#version 300 es
precision mediump float;
uniform sampler2D glyphs;
uniform vec4 colour;
in vec2 uv;
out vec4 result;
void main() {
  float coverage = texture(glyphs, uv).r;
  result = vec4(colour.rgb * colour.a, colour.a) * coverage;  // premultiplied
})";

// Appends `format` of the value, or "--" when it is not known; in place, so a string with room
// allocates nothing.
void append_number(std::string& out, double value, const char* format) {
  if (!std::isfinite(value)) {
    out.append("--");
    return;
  }
  char s[32];
  std::snprintf(s, sizeof s, format, value);
  out.append(s);
}

constexpr int atlas_width = 512;
constexpr int white_size = 2;  // the white texels at the atlas' top left, for boxes
// Room reserved for a frame's texts and vertices (a longer text grows them once).
constexpr std::size_t kReservedChars = 512, kReservedLines = 16, kReservedFloats = 1 << 16;

// The status line's fields into `f`, its strings reused; how many there are.
std::size_t status_fields_into(const HudState& s, std::array<std::string, kHudFields>& f) {
  f[0].assign(s.tracking);
  append_number(f[1].assign("pose "), s.pose_age_ms, "%.0f ms");
  append_number(f[2].assign("FRE "), s.fre_mm, "%.2f mm");
  f[3].clear();
  append_number(f[3], s.frames_per_second, "%.1f");
  f[3].append(" fps");
  append_number(f[4].assign("latency "), s.latency_ms, "%.0f ms");
  if (s.tip_nearest.empty()) return 5;
  append_number(f[5].assign("tip "), s.tip_distance_mm, "%.1f mm");
  f[5].append(" from ").append(s.tip_nearest);
  return 6;
}

void banner_into(const HudState& s, std::string& out) {
  out.clear();
  if (s.overlay_shown) return;
  out.append("OVERLAY HIDDEN: ")
      .append(s.hidden_because.empty() ? std::string_view("overlay hidden") : std::string_view(s.hidden_because));
}

void warning_into(const HudState& s, std::string& out) {
  out.clear();
  if (!s.warning.empty()) out.append("WARNING: ").append(s.warning);
}

}  // namespace

std::vector<std::string> hud_status_fields(const HudState& s) {
  std::array<std::string, kHudFields> f;
  const std::size_t n = status_fields_into(s, f);
  return {f.begin(), f.begin() + static_cast<std::ptrdiff_t>(n)};
}

std::string hud_status_line(const HudState& s) {
  std::string line;
  for (const std::string& field : hud_status_fields(s)) line.append(line.empty() ? "" : "  ").append(field);
  return line;
}

std::string hud_banner(const HudState& s) {
  std::string banner;
  banner_into(s, banner);
  return banner;
}

std::string hud_warning(const HudState& s) {
  std::string warning;
  warning_into(s, warning);
  return warning;
}

core::Result<HudLayer> HudLayer::create(const HudFont& font, std::uint32_t width, std::uint32_t height) {
  if (width == 0 || height == 0) return core::invalid("HUD", "the target has no pixels");
  if (font.pixel_height < 6 || font.pixel_height > 200)
    return core::invalid("HUD", "the font's pixel height must be 6 to 200");
  FT_Library library = nullptr;
  if (FT_Init_FreeType(&library) != 0) return core::invalid("HUD", "FreeType did not start");
  const std::unique_ptr<FT_LibraryRec_, decltype(&FT_Done_FreeType)> library_owner(library, FT_Done_FreeType);
  FT_Face face = nullptr;
  if (const FT_Error e = FT_New_Face(library, font.path.c_str(), 0, &face); e != 0)
    return core::invalid("HUD", font.path + ": is not a font FreeType reads (FreeType error " + std::to_string(e) +
                                    "; Debian's fonts-dejavu-core has the default)");
  const std::unique_ptr<FT_FaceRec_, decltype(&FT_Done_Face)> face_owner(face, FT_Done_Face);
  if (FT_Set_Pixel_Sizes(face, 0, static_cast<FT_UInt>(font.pixel_height)) != 0)
    return core::invalid("HUD", font.path + ": has no size " + std::to_string(font.pixel_height));

  HudLayer hud;
  hud.width_ = width;
  hud.height_ = height;
  hud.line_height_ = static_cast<int>(face->size->metrics.height >> 6);
  hud.ascender_ = static_cast<int>(face->size->metrics.ascender >> 6);
  // Shelf packing, a pixel apart, after the white texels.
  std::vector<std::vector<std::uint8_t>> bitmaps(hud.glyphs_.size());
  int x = white_size + 1, y = 0, shelf = white_size;
  for (std::size_t i = 0; i < hud.glyphs_.size(); ++i) {
    if (FT_Load_Char(face, static_cast<FT_ULong>(' ' + i), FT_LOAD_RENDER) != 0)
      return core::invalid("HUD", font.path + ": cannot draw '" + std::string(1, static_cast<char>(' ' + i)) + "'");
    const FT_GlyphSlot g = face->glyph;
    Glyph& glyph = hud.glyphs_[i];
    glyph.width = static_cast<int>(g->bitmap.width);
    glyph.height = static_cast<int>(g->bitmap.rows);
    glyph.left = g->bitmap_left;
    glyph.top = g->bitmap_top;
    glyph.advance = static_cast<double>(g->advance.x) / 64.0;
    if (glyph.width > atlas_width) return core::invalid("HUD", font.path + ": glyphs wider than the atlas");
    if (x + glyph.width > atlas_width) x = 0, y += shelf + 1, shelf = 0;
    glyph.atlas_x = x;
    glyph.atlas_y = y;
    x += glyph.width + 1;
    shelf = std::max(shelf, glyph.height);
    bitmaps[i].resize(static_cast<std::size_t>(glyph.width * glyph.height));
    for (int r = 0; r < glyph.height; ++r)
      std::copy_n(g->bitmap.buffer + static_cast<std::ptrdiff_t>(r) * g->bitmap.pitch, glyph.width,
                  &bitmaps[i][static_cast<std::size_t>(r * glyph.width)]);
  }
  hud.atlas_width_ = atlas_width;
  hud.atlas_height_ = y + shelf + 1;
  std::vector<std::uint8_t> atlas(static_cast<std::size_t>(hud.atlas_width_ * hud.atlas_height_), 0);
  for (int r = 0; r < white_size; ++r) std::fill_n(&atlas[static_cast<std::size_t>(r * atlas_width)], white_size, 255);
  for (std::size_t i = 0; i < hud.glyphs_.size(); ++i) {
    const Glyph& g = hud.glyphs_[i];
    for (int r = 0; r < g.height; ++r)
      std::copy_n(&bitmaps[i][static_cast<std::size_t>(r * g.width)], g.width,
                  &atlas[static_cast<std::size_t>((g.atlas_y + r) * atlas_width + g.atlas_x)]);
  }
  hud.atlas_ = make_texture(GL_TEXTURE_2D);
  glBindTexture(GL_TEXTURE_2D, hud.atlas_.name());
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_R8, hud.atlas_width_, hud.atlas_height_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, hud.atlas_width_, hud.atlas_height_, GL_RED, GL_UNSIGNED_BYTE, atlas.data());
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  for (const GLenum filter : {GL_TEXTURE_MIN_FILTER, GL_TEXTURE_MAG_FILTER})
    glTexParameteri(GL_TEXTURE_2D, filter, GL_NEAREST);
  hud.quads_ = make_buffer();
  auto program = make_program("HUD text", vertex_source, fragment_source);
  if (!program) return program.error();
  hud.program_ = std::move(program.value());
  glUseProgram(hud.program_.name());
  glUniform1i(glGetUniformLocation(hud.program_.name(), "glyphs"), 0);
  glUniform2f(glGetUniformLocation(hud.program_.name(), "target_size"), static_cast<float>(width),
              static_cast<float>(height));
  if (const GLenum e = glGetError(); e != GL_NO_ERROR)
    return core::Error{core::ErrorKind::unsupported, "HUD: GL setup failed (GL error " + std::to_string(e) + ")"};
  for (std::string& f : hud.fields_) f.reserve(kReservedChars);
  hud.field_views_.reserve(kHudFields);
  hud.words_.reserve(kReservedChars);
  hud.lines_.resize(kReservedLines);
  for (std::string& l : hud.lines_) l.reserve(kReservedChars);
  hud.longer_.reserve(kReservedChars);
  hud.banner_.reserve(kReservedChars);
  hud.warning_.reserve(kReservedChars);
  hud.boxes_.reserve(64);
  hud.vertices_.reserve(kReservedFloats);
  return hud;
}

const HudLayer::Glyph& HudLayer::glyph(char c) const {
  const bool printable = c >= ' ' && c <= '~';
  return glyphs_[static_cast<std::size_t>((printable ? c : '?') - ' ')];
}

TextBox HudLayer::measure(const std::string& text) const {
  TextBox box{1e9, 1e9, -1e9, -1e9, 0};
  for (const char c : text) {
    const Glyph& g = glyph(c);
    if (g.width > 0 && g.height > 0) {
      const double left = std::round(box.advance) + g.left;
      box.left = std::min(box.left, left);
      box.right = std::max(box.right, left + g.width);
      box.top = std::min(box.top, -static_cast<double>(g.top));
      box.bottom = std::max(box.bottom, static_cast<double>(g.height - g.top));
    }
    box.advance += g.advance;
  }
  if (box.left > box.right) box.left = box.right = box.top = box.bottom = 0;  // nothing with ink
  return box;
}

void HudLayer::append_quad(std::vector<float>& quads, double x0, double y0, double x1, double y1, double u0, double v0,
                           double u1, double v1) const {
  const double w = atlas_width_, h = atlas_height_;
  const double corners[6][4] = {{x0, y0, u0, v0}, {x1, y0, u1, v0}, {x1, y1, u1, v1},
                                {x0, y0, u0, v0}, {x1, y1, u1, v1}, {x0, y1, u0, v1}};
  for (const auto& c : corners) {
    quads.push_back(static_cast<float>(c[0]));
    quads.push_back(static_cast<float>(c[1]));
    quads.push_back(static_cast<float>(c[2] / w));
    quads.push_back(static_cast<float>(c[3] / h));
  }
}

void HudLayer::append_text(std::vector<float>& quads, const std::string& text, double x, double baseline_y) const {
  double pen = std::round(x);
  const double baseline = std::round(baseline_y);
  for (const char c : text) {
    const Glyph& g = glyph(c);
    if (g.width > 0 && g.height > 0) {
      const double left = std::round(pen) + g.left, top = baseline - g.top;
      append_quad(quads, left, top, left + g.width, top + g.height, g.atlas_x, g.atlas_y, g.atlas_x + g.width,
                  g.atlas_y + g.height);
    }
    pen += g.advance;
  }
}

void HudLayer::flush(const std::vector<float>& quads, const Eigen::Vector4f& colour) const {
  if (quads.empty()) return;
  const GLuint p = program_.name();
  glUseProgram(p);
  glUniform4f(glGetUniformLocation(p, "colour"), colour[0], colour[1], colour[2], colour[3]);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, atlas_.name());
  glBindBuffer(GL_ARRAY_BUFFER, quads_.name());
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(quads.size() * sizeof(float)), quads.data(), GL_STREAM_DRAW);
  glEnableVertexAttribArray(0);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 4 * sizeof(float), nullptr);
  glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, 4 * sizeof(float), reinterpret_cast<const void*>(2 * sizeof(float)));
  glEnable(GL_BLEND);
  glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  glDisable(GL_DEPTH_TEST);
  glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(quads.size() / 4));
  glDisable(GL_BLEND);
  glDisableVertexAttribArray(0);
  glDisableVertexAttribArray(1);
  glBindBuffer(GL_ARRAY_BUFFER, 0);
}

void HudLayer::append_flat_triangle(std::vector<float>& triangles, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                    const Eigen::Vector2d& c) const {
  const double white = 1.0;  // the white texels' middle
  for (const Eigen::Vector2d* p : {&a, &b, &c}) {
    triangles.push_back(static_cast<float>(p->x()));
    triangles.push_back(static_cast<float>(p->y()));
    triangles.push_back(static_cast<float>(white / atlas_width_));
    triangles.push_back(static_cast<float>(white / atlas_height_));
  }
}

void HudLayer::draw_line(const Eigen::Vector2d& from, const Eigen::Vector2d& to, double width,
                         const Eigen::Vector4f& colour) const {
  const Eigen::Vector2d along = to - from;
  if (!(along.norm() > 0) || !along.allFinite()) return;
  const Eigen::Vector2d d = along.normalized() * (width / 2), n(-d.y(), d.x());
  const Eigen::Vector2d a = from - d + n, b = to + d + n, c = to + d - n, e = from - d - n;
  vertices_.clear();
  append_flat_triangle(vertices_, a, b, c);
  append_flat_triangle(vertices_, a, c, e);
  flush(vertices_, colour);
}

void HudLayer::draw_disc(const Eigen::Vector2d& centre, double radius, const Eigen::Vector4f& colour) const {
  if (!centre.allFinite() || !(radius > 0)) return;
  vertices_.clear();
  const int sides = 24;
  for (int i = 0; i < sides; ++i) {
    const double a0 = 2 * std::numbers::pi * i / sides, a1 = 2 * std::numbers::pi * (i + 1) / sides;
    append_flat_triangle(vertices_, centre, centre + radius * Eigen::Vector2d(std::cos(a0), std::sin(a0)),
                         centre + radius * Eigen::Vector2d(std::cos(a1), std::sin(a1)));
  }
  flush(vertices_, colour);
}

void HudLayer::draw_text(const std::string& text, double x, double baseline_y, const Eigen::Vector4f& colour) const {
  vertices_.clear();
  append_text(vertices_, text, x, baseline_y);
  flush(vertices_, colour);
}

std::size_t HudLayer::wrap_into(std::span<const std::string_view> pieces, std::string_view separator, double width,
                                std::vector<std::string>& lines) const {
  std::size_t n = 0;
  const auto line = [&]() -> std::string& {
    if (lines.size() <= n) lines.emplace_back().reserve(kReservedChars);
    return lines[n];
  };
  line().clear();
  for (const std::string_view piece : pieces) {
    std::string& current = line();
    longer_.assign(current);
    if (!current.empty()) longer_.append(separator);
    longer_.append(piece);
    if (!current.empty() && measure(longer_).advance > width) {
      ++n;
      line().assign(piece);
    } else {
      current.swap(longer_);  // both keep their storage
    }
  }
  if (!line().empty()) ++n;
  return n;
}

std::size_t HudLayer::wrap_words_into(std::string_view text, double width, std::vector<std::string>& lines) const {
  words_.clear();
  const auto space = [](char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; };
  for (std::size_t i = 0; i < text.size();) {
    if (space(text[i])) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j < text.size() && !space(text[j])) ++j;
    words_.push_back(text.substr(i, j - i));
    i = j;
  }
  return wrap_into(words_, " ", width, lines);
}

std::vector<std::string> HudLayer::wrap(const std::vector<std::string>& pieces, const std::string& separator,
                                        double width) const {
  const std::vector<std::string_view> views(pieces.begin(), pieces.end());
  std::vector<std::string> lines;
  lines.resize(wrap_into(views, separator, width, lines));
  return lines;
}

std::vector<std::string> HudLayer::wrap(const std::string& text, double width) const {
  std::vector<std::string> lines;
  lines.resize(wrap_words_into(text, width, lines));
  return lines;
}

void HudLayer::draw(const HudState& state) const {
  const double margin = 4, w = width_, h = height_;
  const double white = white_size - 0.5;  // inside the white texels, whatever the filter
  const auto band_height = [&](std::size_t lines) { return static_cast<double>(lines) * line_height_ + 2 * margin; };
  // The status line on a dark band along the bottom edge, legible over any video, wrapped to
  // the width between its fields.
  const std::size_t fields = status_fields_into(state, fields_);
  field_views_.assign(fields_.begin(), fields_.begin() + static_cast<std::ptrdiff_t>(fields));
  const std::size_t status = wrap_into(field_views_, "  ", w - 2 * margin, lines_);
  boxes_.clear();
  append_quad(boxes_, 0, h - band_height(status), w, h, 0.5, 0.5, white, white);
  flush(boxes_, {0, 0, 0, 0.6f});
  vertices_.clear();
  for (std::size_t i = 0; i < status; ++i)
    append_text(vertices_, lines_[i], margin,
                h - band_height(status) + margin + ascender_ + static_cast<double>(i) * line_height_);
  flush(vertices_, {1, 1, 1, 1});
  // The banner across the top, then the warning under it, each line centred: never cut,
  // however long the text.
  double top = 0;
  const auto band = [&](const std::string& text, const Eigen::Vector4f& box, const Eigen::Vector4f& ink) {
    if (text.empty()) return;
    const std::size_t lines = wrap_words_into(text, w - 2 * margin, lines_);
    boxes_.clear();
    append_quad(boxes_, 0, top, w, top + band_height(lines), 0.5, 0.5, white, white);
    flush(boxes_, box);
    vertices_.clear();
    for (std::size_t i = 0; i < lines; ++i)
      append_text(vertices_, lines_[i], std::max(margin, (w - measure(lines_[i]).advance) / 2),
                  top + margin + ascender_ + static_cast<double>(i) * line_height_);
    flush(vertices_, ink);
    top += band_height(lines);
  };
  banner_into(state, banner_);
  band(banner_, {0.8f, 0, 0, 1}, {1, 1, 1, 1});
  warning_into(state, warning_);
  band(warning_, {1, 0.75f, 0, 1}, {0, 0, 0, 1});
}

}  // namespace lapnav::render
