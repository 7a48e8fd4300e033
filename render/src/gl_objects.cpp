#include "lapnav/render/gl_objects.hpp"

#include <array>
#include <atomic>
#include <cstring>
#include <vector>

namespace lapnav::render {
namespace {

std::array<std::atomic<int>, static_cast<std::size_t>(GlKind::count_)> counts{};

void count(GlKind kind, int change) { counts[static_cast<std::size_t>(kind)] += change; }

GlObject made(GlKind kind, GLuint name) {
  count(kind, 1);
  return {kind, name};
}

std::string info_log(GLuint object, bool program) {
  GLint length = 0;
  program ? glGetProgramiv(object, GL_INFO_LOG_LENGTH, &length) : glGetShaderiv(object, GL_INFO_LOG_LENGTH, &length);
  std::vector<char> log(static_cast<std::size_t>(std::max(length, 1)), '\0');
  program ? glGetProgramInfoLog(object, length, nullptr, log.data())
          : glGetShaderInfoLog(object, length, nullptr, log.data());
  std::string text(log.data());
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

core::Result<GLuint> compile(const std::string& name, GLenum type, const char* source) {
  const GLuint shader = glCreateShader(type);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok) return shader;
  const std::string log = info_log(shader, false);
  glDeleteShader(shader);
  return core::Error{core::ErrorKind::unsupported,
                     name + (type == GL_VERTEX_SHADER ? " vertex" : " fragment") + " shader does not compile: " + log};
}

}  // namespace

bool gl_has_extension(const char* name) {
  GLint n = 0;
  glGetIntegerv(GL_NUM_EXTENSIONS, &n);
  for (GLint i = 0; i < n; ++i)
    if (std::strcmp(reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i))), name) == 0)
      return true;
  return false;
}

int live_objects(GlKind kind) { return counts[static_cast<std::size_t>(kind)]; }

GlObject& GlObject::operator=(GlObject&& o) noexcept {
  if (this != &o) {
    GlObject old(std::move(*this));
    kind_ = o.kind_;
    name_ = std::exchange(o.name_, 0);
  }
  return *this;
}

GlObject::~GlObject() {
  if (name_ == 0) return;
  switch (kind_) {
    case GlKind::texture_2d:
    case GlKind::texture_3d: glDeleteTextures(1, &name_); break;
    case GlKind::buffer: glDeleteBuffers(1, &name_); break;
    case GlKind::framebuffer: glDeleteFramebuffers(1, &name_); break;
    case GlKind::renderbuffer: glDeleteRenderbuffers(1, &name_); break;
    case GlKind::program: glDeleteProgram(name_); break;
    case GlKind::count_: break;
  }
  count(kind_, -1);
}

GlObject make_texture(GLenum target) {
  GLuint name = 0;
  glGenTextures(1, &name);
  return made(target == GL_TEXTURE_3D ? GlKind::texture_3d : GlKind::texture_2d, name);
}

GlObject make_buffer() {
  GLuint name = 0;
  glGenBuffers(1, &name);
  return made(GlKind::buffer, name);
}

GlObject make_framebuffer() {
  GLuint name = 0;
  glGenFramebuffers(1, &name);
  return made(GlKind::framebuffer, name);
}

GlObject make_renderbuffer() {
  GLuint name = 0;
  glGenRenderbuffers(1, &name);
  return made(GlKind::renderbuffer, name);
}

core::Result<GlObject> make_program(const std::string& name, const char* vertex_source, const char* fragment_source) {
  auto vertex = compile(name, GL_VERTEX_SHADER, vertex_source);
  if (!vertex) return vertex.error();
  auto fragment = compile(name, GL_FRAGMENT_SHADER, fragment_source);
  if (!fragment) {
    glDeleteShader(vertex.value());
    return fragment.error();
  }
  GlObject program = made(GlKind::program, glCreateProgram());
  glAttachShader(program.name(), vertex.value());
  glAttachShader(program.name(), fragment.value());
  glLinkProgram(program.name());
  glDeleteShader(vertex.value());  // flagged: they go with the program
  glDeleteShader(fragment.value());
  GLint ok = GL_FALSE;
  glGetProgramiv(program.name(), GL_LINK_STATUS, &ok);
  if (!ok)
    return core::Error{core::ErrorKind::unsupported,
                       name + " program does not link: " + info_log(program.name(), true)};
  return program;
}

}  // namespace lapnav::render
