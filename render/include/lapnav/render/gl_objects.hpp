#pragma once
// GL objects owned by value, each kind counted while it lives, so that a test can
// say what a scene created (docs/architecture.md "Scenes": no
// volume, no 3D texture and no volume shader). Shaders compile with their log in the error.
#include <GLES3/gl3.h>

#include <string>
#include <utility>

#include "lapnav/core/result.hpp"

namespace lapnav::render {

enum class GlKind { texture_2d, texture_3d, buffer, framebuffer, renderbuffer, program, count_ };

// Whether the current context offers an extension (GL_NUM_EXTENSIONS, glGetStringi).
bool gl_has_extension(const char* name);

// How many objects of each kind exist now (made here and not yet destroyed).
int live_objects(GlKind kind);

class GlObject {
 public:
  GlObject() = default;
  GlObject(GlKind kind, GLuint name) : kind_(kind), name_(name) {}
  GlObject(GlObject&& o) noexcept : kind_(o.kind_), name_(std::exchange(o.name_, 0)) {}
  GlObject& operator=(GlObject&& o) noexcept;
  ~GlObject();
  GLuint name() const { return name_; }

 private:
  GlKind kind_ = GlKind::texture_2d;
  GLuint name_ = 0;
};

GlObject make_texture(GLenum target);  // GL_TEXTURE_2D or GL_TEXTURE_3D
GlObject make_buffer();
GlObject make_framebuffer();
GlObject make_renderbuffer();
// A program from GLSL ES 3.00 vertex and fragment sources; the compiler's or linker's log
// in the error when it fails.
core::Result<GlObject> make_program(const std::string& name, const char* vertex_source, const char* fragment_source);

}  // namespace lapnav::render
