#include "lapnav/render/egl_context.hpp"

#include <EGL/eglext.h>
#include <GLES3/gl3.h>

#include <cstdio>
#include <cstring>

namespace lapnav::render {
namespace {

core::Error egl_error(const std::string& what) {
  char code[16];
  std::snprintf(code, sizeof code, "0x%04x", static_cast<unsigned>(eglGetError()));
  return core::Error{core::ErrorKind::unsupported, "EGL: " + what + " (error " + code + ")"};
}

bool has_extension(const char* list, const char* name) {
  if (!list) return false;
  const std::size_t n = std::strlen(name);
  for (const char* p = std::strstr(list, name); p; p = std::strstr(p + 1, name))
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  return false;
}

}  // namespace

core::Result<std::unique_ptr<EglContext>> EglContext::create_headless() {
  std::unique_ptr<EglContext> c(new EglContext);
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  const bool surfaceless = has_extension(client, "EGL_MESA_platform_surfaceless");
  if (surfaceless) {
    const auto get_platform_display =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (get_platform_display) c->display_ = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  } else {
    c->display_ = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  }
  if (c->display_ == EGL_NO_DISPLAY) return egl_error(surfaceless ? "no surfaceless display" : "no default display");
  EGLint major = 0, minor = 0;
  if (!eglInitialize(c->display_, &major, &minor)) {
    c->display_ = EGL_NO_DISPLAY;
    return egl_error("the display does not initialise");
  }
  if (!eglBindAPI(EGL_OPENGL_ES_API)) return egl_error("no OpenGL ES API");
  const EGLint config_attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_ES3_BIT, EGL_SURFACE_TYPE, surfaceless ? 0 : EGL_PBUFFER_BIT,
                                      EGL_NONE};
  EGLConfig config = nullptr;
  EGLint configs = 0;
  eglChooseConfig(c->display_, config_attributes, &config, 1, &configs);
  const bool no_config = has_extension(eglQueryString(c->display_, EGL_EXTENSIONS), "EGL_KHR_no_config_context");
  if (configs == 0 && !(surfaceless && no_config)) return egl_error("no GL ES 3 configuration");
  const EGLint context_attributes[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 0, EGL_NONE};
  c->context_ = eglCreateContext(c->display_, configs ? config : EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, context_attributes);
  if (c->context_ == EGL_NO_CONTEXT) return egl_error("no GL ES 3.0 context");
  if (!surfaceless) {
    const EGLint pbuffer[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
    c->surface_ = eglCreatePbufferSurface(c->display_, config, pbuffer);
    if (c->surface_ == EGL_NO_SURFACE) return egl_error("no pbuffer surface");
  }
  if (!eglMakeCurrent(c->display_, c->surface_, c->surface_, c->context_)) return egl_error("the context cannot be made current");
  c->description_ = std::string(surfaceless ? "EGL surfaceless, " : "EGL pbuffer, ") +
                    reinterpret_cast<const char*>(glGetString(GL_RENDERER)) + ", " +
                    reinterpret_cast<const char*>(glGetString(GL_VERSION));
  return c;
}

EglContext::~EglContext() {
  if (display_ == EGL_NO_DISPLAY) return;
  eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  if (surface_ != EGL_NO_SURFACE) eglDestroySurface(display_, surface_);
  if (context_ != EGL_NO_CONTEXT) eglDestroyContext(display_, context_);
  eglTerminate(display_);
}

}  // namespace lapnav::render
