// The X11 window backend (egl_context.hpp). Xlib's headers define macros (Status, None, Bool)
// that clash with ordinary names, so they are included here only, after lapnav's.
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLES3/gl3.h>

#include <cstdlib>
#include <string>

#include "egl_util.hpp"
#include "lapnav/render/egl_context.hpp"

#include <X11/Xlib.h>
#include <X11/Xutil.h>

namespace lapnav::render {

core::Result<std::unique_ptr<EglContext>> EglContext::create_x11_window(std::uint32_t width, std::uint32_t height,
                                                                        const std::string& title) {
  const auto refuse = [](const std::string& why) {
    return core::Error{core::ErrorKind::unsupported, "X11 window: " + why};
  };
  if (width == 0 || height == 0) return refuse("the window needs a size");
  if (!detail::has_extension(eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS), "EGL_EXT_platform_x11"))
    return refuse("this EGL has no X11 platform (EGL_EXT_platform_x11)");
  const char* name = std::getenv("DISPLAY");
  if (!name || !*name) return refuse("DISPLAY is not set: there is no X display to open");
  std::unique_ptr<EglContext> c(new EglContext);
  Display* x = XOpenDisplay(name);
  if (!x) return refuse(std::string("cannot open the X display ") + name);
  c->x_display_ = x;
  const auto get_platform_display =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  c->display_ = get_platform_display ? get_platform_display(EGL_PLATFORM_X11_EXT, x, nullptr) : EGL_NO_DISPLAY;
  if (c->display_ == EGL_NO_DISPLAY || !detail::initialise_display(c->display_)) {
    c->display_ = EGL_NO_DISPLAY;
    return detail::egl_error(std::string("X11 window: the EGL display on ") + name + " does not initialise");
  }
  if (!eglBindAPI(EGL_OPENGL_ES_API)) return detail::egl_error("X11 window: no OpenGL ES API");
  const EGLint config_attributes[] = {EGL_RENDERABLE_TYPE,
                                      EGL_OPENGL_ES3_BIT,
                                      EGL_SURFACE_TYPE,
                                      EGL_WINDOW_BIT,
                                      EGL_RED_SIZE,
                                      8,
                                      EGL_GREEN_SIZE,
                                      8,
                                      EGL_BLUE_SIZE,
                                      8,
                                      EGL_NONE};
  EGLConfig config = nullptr;
  EGLint configs = 0;
  if (!eglChooseConfig(c->display_, config_attributes, &config, 1, &configs) || configs == 0)
    return detail::egl_error("X11 window: no GL ES 3 window configuration with 8-bit colour");
  // A window of the configuration's visual.
  EGLint visual_id = 0;
  eglGetConfigAttrib(c->display_, config, EGL_NATIVE_VISUAL_ID, &visual_id);
  XVisualInfo wanted{};
  wanted.visualid = static_cast<VisualID>(visual_id);
  int visuals = 0;
  XVisualInfo* visual = XGetVisualInfo(x, VisualIDMask, &wanted, &visuals);
  if (!visual) return refuse("the X server has no visual for the EGL configuration");
  const Window root = RootWindow(x, visual->screen);
  XSetWindowAttributes attributes{};
  attributes.colormap = XCreateColormap(x, root, visual->visual, AllocNone);
  attributes.event_mask = StructureNotifyMask | ExposureMask;
  c->x_window_ = XCreateWindow(x, root, 0, 0, width, height, 0, visual->depth, InputOutput, visual->visual,
                               CWColormap | CWEventMask, &attributes);
  XFree(visual);
  XStoreName(x, c->x_window_, title.c_str());
  XMapWindow(x, c->x_window_);
  for (XEvent e;;) {  // drawing before the window is mapped shows nothing
    XNextEvent(x, &e);
    if (e.type == MapNotify) break;
  }
  Window window = c->x_window_;
  c->surface_ = eglCreateWindowSurface(c->display_, config, static_cast<EGLNativeWindowType>(window), nullptr);
  if (c->surface_ == EGL_NO_SURFACE) return detail::egl_error("X11 window: no window surface");
  const EGLint context_attributes[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 0, EGL_NONE};
  c->context_ = eglCreateContext(c->display_, config, EGL_NO_CONTEXT, context_attributes);
  if (c->context_ == EGL_NO_CONTEXT) return detail::egl_error("X11 window: no GL ES 3.0 context");
  if (!eglMakeCurrent(c->display_, c->surface_, c->surface_, c->context_))
    return detail::egl_error("X11 window: the context cannot be made current");
  eglSwapInterval(c->display_, 1);  // one frame per refresh
  c->description_ = std::string("EGL X11 window on ") + name + ", " +
                    reinterpret_cast<const char*>(glGetString(GL_RENDERER)) + ", " +
                    reinterpret_cast<const char*>(glGetString(GL_VERSION));
  return c;
}

namespace detail {

void close_x11_window(void* display, unsigned long window) {
  Display* x = static_cast<Display*>(display);
  if (window != 0) XDestroyWindow(x, window);
  XCloseDisplay(x);
}

}  // namespace detail
}  // namespace lapnav::render
