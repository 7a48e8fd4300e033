#include "lapnav/render/video_layer.hpp"

#include <linux/videodev2.h>

#include <string>
#include <vector>

#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/render/shader_parts.hpp"

namespace lapnav::render {
namespace {

// One texel of the captured layout to RGB, texel for texel (the texture's row 0 is the
// image's top row, as the frame's memory is; flip_height > 0 writes the image upright into a
// target of that height, whose row 0 is its bottom). Both are constants (shader_header): as
// uniforms, llvmpipe would run every layout's branch on every pixel.
std::string convert_fragment(int layout_kind, int flip_height) {
  return shader_header({{"LAYOUT_KIND", layout_kind}, {"FLIP_HEIGHT", flip_height}}) + R"(precision highp float;
precision highp int;
uniform highp sampler2D plane0;
uniform highp sampler2D plane1;
const int layout_kind = LAYOUT_KIND;  // 0 YUYV, 1 UYVY, 2 NV12, 3 RGB24, 4 BGR24
const int flip_height = FLIP_HEIGHT;
out vec4 colour;
// ITU-R BT.601, limited range (Y 16..235, Cb Cr 16..240), in 0..255 units.
vec3 rgb_of(float y, float u, float v) {
  float c = 1.164383 * (y - 16.0);
  return clamp(vec3(c + 1.596027 * (v - 128.0), c - 0.391762 * (u - 128.0) - 0.812968 * (v - 128.0),
                    c + 2.017232 * (u - 128.0)) / 255.0, 0.0, 1.0);
}
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  if (flip_height > 0) p.y = flip_height - 1 - p.y;
  if (layout_kind <= 1) {
    vec4 t = texelFetch(plane0, ivec2(p.x / 2, p.y), 0) * 255.0;
    bool even = (p.x & 1) == 0;
    colour = layout_kind == 0 ? vec4(rgb_of(even ? t.r : t.b, t.g, t.a), 1.0)
                              : vec4(rgb_of(even ? t.g : t.a, t.r, t.b), 1.0);
  } else if (layout_kind == 2) {
    vec2 uv = texelFetch(plane1, p / 2, 0).rg * 255.0;
    colour = vec4(rgb_of(texelFetch(plane0, p, 0).r * 255.0, uv.x, uv.y), 1.0);
  } else {
    vec3 t = texelFetch(plane0, p, 0).rgb;
    colour = vec4(layout_kind == 3 ? t : t.bgr, 1.0);
  }
})";
}

const char* const grid_vertex = R"(#version 300 es
in vec2 corner;  // normalised device coordinates of a corrected-image point
in vec2 source;  // the captured pixel it shows (pixel centres at whole numbers)
out vec2 source_px;
void main() {
  source_px = source;
  gl_Position = vec4(corner, 0.0, 1.0);
})";

// The undistortion's fragment: the source point from the grid's interpolation or the map,
// then the converted frame sampled there (or the point itself, for measuring).
std::string undistort_fragment(Undistortion u, bool coordinates) {
  std::string s = "#version 300 es\nprecision highp float;\nprecision highp int;\n";
  s += u == Undistortion::grid ? "in vec2 source_px;\n"
                               : "uniform highp sampler2D source_map;\nuniform int corrected_height;\n";
  s += R"(uniform highp sampler2D rgb;
uniform vec2 source_size;
out vec4 colour;
void main() {
)";
  s += u == Undistortion::grid ? "  vec2 s = source_px;\n"
                               : "  vec2 s = texelFetch(source_map, ivec2(int(gl_FragCoord.x), corrected_height - 1 - "
                                 "int(gl_FragCoord.y)), 0).rg;\n";
  s += coordinates ? "  colour = vec4(s, 0.0, 1.0);\n}\n" : R"(  vec2 st = (s + 0.5) / source_size;
  bool inside = all(greaterThanEqual(st, vec2(0.0))) && all(lessThanEqual(st, vec2(1.0)));
  colour = inside ? vec4(texture(rgb, st).rgb, 1.0) : vec4(0.0, 0.0, 0.0, 1.0);
}
)";
  return s;
}

struct Layout {
  int kind;  // as the convert shader numbers them
  const char* name;
};

std::optional<Layout> layout_of(std::uint32_t fourcc) {
  switch (fourcc) {
    case V4L2_PIX_FMT_YUYV: return Layout{0, "YUYV"};
    case V4L2_PIX_FMT_UYVY: return Layout{1, "UYVY"};
    case V4L2_PIX_FMT_NV12: return Layout{2, "NV12"};
    case V4L2_PIX_FMT_RGB24: return Layout{3, "RGB3"};
    case V4L2_PIX_FMT_BGR24: return Layout{4, "BGR3"};
    default: return std::nullopt;
  }
}

GlObject texture(GLenum internal, GLsizei w, GLsizei h, GLint filter) {
  GlObject t = make_texture(GL_TEXTURE_2D);
  glBindTexture(GL_TEXTURE_2D, t.name());
  glTexStorage2D(GL_TEXTURE_2D, 1, internal, w, h);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, filter);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, filter);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  return t;
}

// The corrected image is the captured one: no distortion and the same pinhole.
bool same_image(const core::CameraModel& lens, const core::CameraModel& corrected) {
  const bool distortion_free = lens.distortion == core::DistortionModel::radial_tangential && lens.k1 == 0 &&
                               lens.k2 == 0 && lens.p1 == 0 && lens.p2 == 0 && lens.k3 == 0 && lens.k4 == 0 &&
                               lens.k5 == 0 && lens.k6 == 0;
  return distortion_free && lens.width == corrected.width && lens.height == corrected.height &&
         lens.fx == corrected.fx && lens.fy == corrected.fy && lens.cx == corrected.cx && lens.cy == corrected.cy &&
         lens.skew == corrected.skew;
}

void upload_plane(const GlObject& t, GLsizei w, GLsizei h, GLenum format, std::uint32_t row_texels,
                  const std::uint8_t* data) {
  glBindTexture(GL_TEXTURE_2D, t.name());
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, static_cast<GLint>(row_texels));
  glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, w, h, format, GL_UNSIGNED_BYTE, data);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
}

}  // namespace

core::Result<VideoLayer> VideoLayer::create(const core::CameraModel& lens, const core::CameraModel& corrected,
                                            std::uint32_t fourcc, const VideoLayerOptions& options) {
  const auto layout = layout_of(fourcc);
  if (!layout)
    return core::Error{core::ErrorKind::unsupported,
                       "the video layer takes YUYV, UYVY, NV12, RGB3 or BGR3 frames, not " +
                           camera::fourcc_name(fourcc) + " (MJPEG is decoded on the CPU first)"};
  if (lens.width < 2 || lens.height < 2 || lens.width % 2 || lens.height % 2 || corrected.width == 0 ||
      corrected.height == 0)
    return core::invalid("the video layer needs even, non-empty frame sizes");
  if (options.undistortion == Undistortion::grid && (options.grid_n < 1 || options.grid_n > 1024))
    return core::invalid("the undistortion grid must have 1 to 1024 quads a side");
  VideoLayer v;
  v.fourcc_ = fourcc;
  v.width_ = lens.width;
  v.height_ = lens.height;
  v.undistortion_ = options.undistortion;
  const auto w = static_cast<GLsizei>(lens.width), h = static_cast<GLsizei>(lens.height);
  switch (layout->kind) {
    case 0:
    case 1: v.plane0_ = texture(GL_RGBA8, w / 2, h, GL_NEAREST); break;
    case 2:
      v.plane0_ = texture(GL_R8, w, h, GL_NEAREST);
      v.plane1_ = texture(GL_RG8, w / 2, h / 2, GL_NEAREST);
      break;
    default: v.plane0_ = texture(GL_RGB8, w, h, GL_NEAREST); break;
  }
  v.rgb_ = texture(GL_RGBA8, w, h, GL_LINEAR);
  v.rgb_framebuffer_ = make_framebuffer();
  GLint bound = 0;  // the caller's target stays bound
  glGetIntegerv(GL_FRAMEBUFFER_BINDING, &bound);
  glBindFramebuffer(GL_FRAMEBUFFER, v.rgb_framebuffer_.name());
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, v.rgb_.name(), 0);
  const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(bound));
  if (status != GL_FRAMEBUFFER_COMPLETE)
    return core::Error{core::ErrorKind::unsupported, "this GL cannot render into the video layer's RGBA texture"};

  v.as_captured_ = same_image(lens, corrected);
  for (const bool into_target : {false, true}) {
    auto convert = make_program(into_target ? "video conversion into the target" : "video conversion",
                                full_screen_vertex, convert_fragment(layout->kind, into_target ? h : 0).c_str());
    if (!convert) return convert.error();
    const GLuint name = convert.value().name();
    glUseProgram(name);
    glUniform1i(glGetUniformLocation(name, "plane0"), 0);
    glUniform1i(glGetUniformLocation(name, "plane1"), 1);
    (into_target ? v.convert_into_target_ : v.convert_) = std::move(convert.value());
  }

  const bool grid = options.undistortion == Undistortion::grid;
  const char* vertex = grid ? grid_vertex : full_screen_vertex;
  for (const bool coordinates : {false, true}) {
    auto p = make_program(coordinates ? "undistortion coordinates" : "undistortion", vertex,
                          undistort_fragment(options.undistortion, coordinates).c_str());
    if (!p) return p.error();
    glUseProgram(p.value().name());
    glUniform1i(glGetUniformLocation(p.value().name(), "rgb"), 0);
    glUniform1i(glGetUniformLocation(p.value().name(), "source_map"), 1);
    glUniform1i(glGetUniformLocation(p.value().name(), "corrected_height"), static_cast<GLint>(corrected.height));
    glUniform2f(glGetUniformLocation(p.value().name(), "source_size"), static_cast<float>(lens.width),
                static_cast<float>(lens.height));
    (coordinates ? v.coordinates_ : v.undistort_) = std::move(p.value());
  }

  if (grid) {
    // Vertices on the corrected image's pixel edges; each carries its exact source point.
    const int n = options.grid_n;
    const double cw = corrected.width, ch = corrected.height;
    std::vector<float> vertices;
    vertices.reserve(static_cast<std::size_t>(n * n * 6 * 4));
    const auto corner = [&](int i, int j) {
      const double x = cw * i / n, y = ch * j / n;
      const Eigen::Vector2d s = core::undistortion_source(lens, corrected, {x - 0.5, y - 0.5});
      for (const double value : {2 * x / cw - 1, 1 - 2 * y / ch, s.x(), s.y()})
        vertices.push_back(static_cast<float>(value));
    };
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        for (const auto& [a, b] : {std::pair{i, j}, {i + 1, j}, {i + 1, j + 1}, {i, j}, {i + 1, j + 1}, {i, j + 1}})
          corner(a, b);
    v.grid_ = make_buffer();
    glBindBuffer(GL_ARRAY_BUFFER, v.grid_.name());
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices.size() * sizeof(float)), vertices.data(),
                 GL_STATIC_DRAW);
    glBindBuffer(GL_ARRAY_BUFFER, 0);
    v.grid_vertices_ = static_cast<GLsizei>(vertices.size() / 4);
  } else {
    const core::UndistortionMap m = core::make_undistortion_map(lens, corrected);
    std::vector<float> interleaved(m.source_x.size() * 2);
    for (std::size_t i = 0; i < m.source_x.size(); ++i)
      interleaved[2 * i] = m.source_x[i], interleaved[2 * i + 1] = m.source_y[i];
    v.map_ = texture(GL_RG32F, static_cast<GLsizei>(m.width), static_cast<GLsizei>(m.height), GL_NEAREST);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, static_cast<GLsizei>(m.width), static_cast<GLsizei>(m.height), GL_RG,
                    GL_FLOAT, interleaved.data());
  }
  if (const GLenum e = glGetError(); e != GL_NO_ERROR)
    return core::Error{core::ErrorKind::unsupported,
                       "the video layer's GL setup failed (GL error " + std::to_string(e) + ")"};
  return v;
}

core::Status VideoLayer::upload(const camera::Frame& frame) {
  if (frame.fourcc != fourcc_ || frame.width != width_ || frame.height != height_)
    return core::invalid("a " + camera::fourcc_name(frame.fourcc) + " " + std::to_string(frame.width) + "x" +
                         std::to_string(frame.height) + " frame for a " + camera::fourcc_name(fourcc_) + " " +
                         std::to_string(width_) + "x" + std::to_string(height_) + " video layer");
  const int kind = layout_of(fourcc_)->kind;
  const std::uint32_t texel_bytes = kind <= 1   ? 4
                                    : kind == 2 ? 1
                                                : 3,
                      row_bytes = width_ * (kind <= 1   ? 2
                                            : kind == 2 ? 1
                                                        : 3);
  const std::uint32_t stride = frame.bytesperline ? frame.bytesperline : row_bytes;
  const std::size_t needed = std::size_t{stride} * height_ * (kind == 2 ? 3 : 2) / 2;
  if (stride < row_bytes || stride % texel_bytes ||
      frame.data.size() < (kind == 2 ? needed : std::size_t{stride} * height_))
    return core::invalid("a frame shorter than its size and stride need");
  const auto w = static_cast<GLsizei>(width_), h = static_cast<GLsizei>(height_);
  switch (kind) {
    case 0:
    case 1: upload_plane(plane0_, w / 2, h, GL_RGBA, stride / 4, frame.data.data()); break;
    case 2:
      upload_plane(plane0_, w, h, GL_RED, stride, frame.data.data());
      upload_plane(plane1_, w / 2, h / 2, GL_RG, stride / 2, frame.data.data() + std::size_t{stride} * height_);
      break;
    default: upload_plane(plane0_, w, h, GL_RGB, stride / 3, frame.data.data()); break;
  }
  if (as_captured_) return {};  // converted as it is drawn
  GLint framebuffer = 0, viewport[4];
  glGetIntegerv(GL_FRAMEBUFFER_BINDING, &framebuffer);
  glGetIntegerv(GL_VIEWPORT, viewport);
  glBindFramebuffer(GL_FRAMEBUFFER, rgb_framebuffer_.name());
  glViewport(0, 0, w, h);
  glDisable(GL_BLEND);
  glDisable(GL_DEPTH_TEST);
  convert_with(convert_);
  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(framebuffer));
  glViewport(viewport[0], viewport[1], viewport[2], viewport[3]);
  return {};
}

void VideoLayer::convert_with(const GlObject& program) const {
  glUseProgram(program.name());
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, plane0_.name());
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D, plane1_.name());
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glActiveTexture(GL_TEXTURE0);
}

void VideoLayer::draw_with(const GlObject& program) const {
  glDisable(GL_DEPTH_TEST);
  glUseProgram(program.name());
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, rgb_.name());
  if (undistortion_ == Undistortion::map) {
    glActiveTexture(GL_TEXTURE1);
    glBindTexture(GL_TEXTURE_2D, map_.name());
    glActiveTexture(GL_TEXTURE0);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    return;
  }
  glBindBuffer(GL_ARRAY_BUFFER, grid_.name());
  const auto corner = static_cast<GLuint>(glGetAttribLocation(program.name(), "corner")),
             source = static_cast<GLuint>(glGetAttribLocation(program.name(), "source"));
  glEnableVertexAttribArray(corner);
  glEnableVertexAttribArray(source);
  glVertexAttribPointer(corner, 2, GL_FLOAT, GL_FALSE, 4 * sizeof(float), nullptr);
  glVertexAttribPointer(source, 2, GL_FLOAT, GL_FALSE, 4 * sizeof(float),
                        reinterpret_cast<const void*>(2 * sizeof(float)));
  glDrawArrays(GL_TRIANGLES, 0, grid_vertices_);
  glDisableVertexAttribArray(corner);
  glDisableVertexAttribArray(source);
  glBindBuffer(GL_ARRAY_BUFFER, 0);
}

void VideoLayer::draw() const {
  if (!as_captured_) {
    draw_with(undistort_);
    return;
  }
  // One pass, the conversion straight into the target: half the fragments of the two passes,
  // and the same 8-bit colours (the undistortion's bilinear sample of an identity map falls on
  // texel centres).
  glDisable(GL_DEPTH_TEST);
  convert_with(convert_into_target_);
}

void VideoLayer::draw_source_coordinates() const { draw_with(coordinates_); }

}  // namespace lapnav::render
