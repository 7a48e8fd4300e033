#include "lapnav/render/egl_context.hpp"

#include <EGL/eglext.h>
#include <GLES3/gl3.h>

#include <map>
#include <mutex>

#include "egl_util.hpp"

namespace lapnav::render {
namespace detail {
namespace {
// Made on first use: contexts may be made during other files' static initialisation.
struct DisplayUsers {
  std::mutex mutex;
  std::map<EGLDisplay, int> count;
};
DisplayUsers& display_users() {
  static DisplayUsers users;
  return users;
}
}  // namespace

bool initialise_display(EGLDisplay display) {
  DisplayUsers& all = display_users();
  const std::lock_guard lock(all.mutex);
  int& users = all.count[display];
  EGLint major = 0, minor = 0;
  if (users == 0 && !eglInitialize(display, &major, &minor)) {
    all.count.erase(display);
    return false;
  }
  ++users;
  return true;
}

void release_display(EGLDisplay display, bool terminate_when_unused) {
  DisplayUsers& all = display_users();
  const std::lock_guard lock(all.mutex);
  const auto it = all.count.find(display);
  if (it == all.count.end() || --it->second > 0 || !terminate_when_unused) return;
  all.count.erase(it);
  eglTerminate(display);
}

}  // namespace detail

core::Result<std::unique_ptr<EglContext>> EglContext::create_headless() {
  std::unique_ptr<EglContext> c(new EglContext);
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  const bool surfaceless = detail::has_extension(client, "EGL_MESA_platform_surfaceless");
  if (surfaceless) {
    const auto get_platform_display =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (get_platform_display)
      c->display_ = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  } else {
    c->display_ = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  }
  if (c->display_ == EGL_NO_DISPLAY)
    return detail::egl_error(surfaceless ? "no surfaceless display" : "no default display");
  if (!detail::initialise_display(c->display_)) {
    c->display_ = EGL_NO_DISPLAY;
    return detail::egl_error("the display does not initialise");
  }
  if (!eglBindAPI(EGL_OPENGL_ES_API)) return detail::egl_error("no OpenGL ES API");
  const EGLint config_attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_ES3_BIT, EGL_SURFACE_TYPE,
                                      surfaceless ? 0 : EGL_PBUFFER_BIT, EGL_NONE};
  EGLConfig config = nullptr;
  EGLint configs = 0;
  eglChooseConfig(c->display_, config_attributes, &config, 1, &configs);
  const bool no_config =
      detail::has_extension(eglQueryString(c->display_, EGL_EXTENSIONS), "EGL_KHR_no_config_context");
  if (configs == 0 && !(surfaceless && no_config)) return detail::egl_error("no GL ES 3 configuration");
  const EGLint context_attributes[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 0, EGL_NONE};
  c->context_ = eglCreateContext(c->display_, configs ? config : EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, context_attributes);
  if (c->context_ == EGL_NO_CONTEXT) return detail::egl_error("no GL ES 3.0 context");
  if (!surfaceless) {
    const EGLint pbuffer[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
    c->surface_ = eglCreatePbufferSurface(c->display_, config, pbuffer);
    if (c->surface_ == EGL_NO_SURFACE) return detail::egl_error("no pbuffer surface");
  }
  if (!eglMakeCurrent(c->display_, c->surface_, c->surface_, c->context_))
    return detail::egl_error("the context cannot be made current");
  c->description_ = std::string(surfaceless ? "EGL surfaceless, " : "EGL pbuffer, ") +
                    reinterpret_cast<const char*>(glGetString(GL_RENDERER)) + ", " +
                    reinterpret_cast<const char*>(glGetString(GL_VERSION));
  return c;
}

bool EglContext::make_current() const { return eglMakeCurrent(display_, surface_, surface_, context_) == EGL_TRUE; }

core::Status EglContext::present() {
  if (x_window_ == 0) return core::invalid("EGL: a headless context has no window to present");
  if (!eglSwapBuffers(display_, surface_))
    return detail::egl_error("the window's frame was not shown (eglSwapBuffers)");
  return {};
}

core::Status EglContext::present(const RenderTarget& target) {
  // An offscreen target, not the window, is drawn into: the labels' depth sharing needs its own depth.
  glBindFramebuffer(GL_READ_FRAMEBUFFER, target.framebuffer());
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  const auto w = static_cast<GLint>(target.width()), h = static_cast<GLint>(target.height());
  glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  return present();
}

void EglContext::finish() const { glFinish(); }

bool EglContext::gl_error() const {
  bool any = false;
  while (glGetError() != GL_NO_ERROR) any = true;
  return any;
}

EglContext::~EglContext() {
  if (display_ != EGL_NO_DISPLAY) {
    // Released only where it is current: another context may be current on this thread.
    if (eglGetCurrentContext() == context_) eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (surface_ != EGL_NO_SURFACE) eglDestroySurface(display_, surface_);
    if (context_ != EGL_NO_CONTEXT) eglDestroyContext(display_, context_);
    // A window's display goes with its X connection; the headless one stays initialised for the
    // process (terminating it unloads Mesa's driver, which leaks what it allocated).
    detail::release_display(display_, x_display_ != nullptr);
  }
  if (x_display_) detail::close_x11_window(x_display_, x_window_);
}

}  // namespace lapnav::render
