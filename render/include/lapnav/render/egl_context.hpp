#pragma once
// A GL ES 3 context through EGL (docs/architecture.md "Layers").
//   headless    Mesa's surfaceless platform (EGL_MESA_platform_surfaceless), which draws into
//               framebuffer objects only; where a driver lacks it, a 1x1 pbuffer on the default
//               display. Tests, CI and the simulator use these (Mesa llvmpipe here).
//   X11 window  a window on the X display (EGL_EXT_platform_x11) for desktop use: the default
//               framebuffer is the window, present() shows it at the display's refresh.
// The unit's monitor (GBM/KMS) and Wayland are not built yet. A backend that cannot start says
// which one and why.
#include <EGL/egl.h>

#include <cstdint>
#include <memory>
#include <string>

#include "lapnav/core/result.hpp"
#include "lapnav/render/render_target.hpp"

namespace lapnav::render {

class EglContext {
 public:
  // Creates the context and makes it current on this thread; the reason when it cannot.
  static core::Result<std::unique_ptr<EglContext>> create_headless();
  // A width x height window titled `title` on $DISPLAY.
  static core::Result<std::unique_ptr<EglContext>> create_x11_window(std::uint32_t width, std::uint32_t height,
                                                                     const std::string& title);
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  const std::string& description() const { return description_; }  // platform, GL_RENDERER, GL_VERSION
  // Makes it current on this thread again (after another context was); false if EGL refuses.
  bool make_current() const;
  // A window's: shows what was drawn into the default framebuffer (eglSwapBuffers, one frame
  // per refresh); headless contexts have nothing to show.
  core::Status present();
  // The same for what was drawn into `target`: copied into the window, then shown.
  core::Status present(const RenderTarget& target);
  // Waits until the GPU has done everything asked of it so far (glFinish): a frame's time
  // measured after it is the frame's.
  void finish() const;
  // Whether GL has reported an error since the last call (a bug wherever it is ever true).
  bool gl_error() const;
  unsigned long x11_window() const { return x_window_; }  // for tests that read the window back

 private:
  EglContext() = default;
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
  EGLSurface surface_ = EGL_NO_SURFACE;
  void* x_display_ = nullptr;  // Display*, kept out of this header with Xlib's macros
  unsigned long x_window_ = 0;
  std::string description_;
};

// Code that makes its own context current on a thread it does not own (a simulated device
// painting from whichever thread calls the driver) leaves that thread as it found it: the
// thread's current context, display and surfaces are restored when this goes.
class CurrentContextRestorer {
 public:
  CurrentContextRestorer()
      : display_(eglGetCurrentDisplay()),
        context_(eglGetCurrentContext()),
        draw_(eglGetCurrentSurface(EGL_DRAW)),
        read_(eglGetCurrentSurface(EGL_READ)) {}
  ~CurrentContextRestorer() {
    if (context_ != EGL_NO_CONTEXT)
      eglMakeCurrent(display_, draw_, read_, context_);
    else if (eglGetCurrentContext() != EGL_NO_CONTEXT)
      eglMakeCurrent(eglGetCurrentDisplay(), EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }
  CurrentContextRestorer(const CurrentContextRestorer&) = delete;
  CurrentContextRestorer& operator=(const CurrentContextRestorer&) = delete;

 private:
  EGLDisplay display_;
  EGLContext context_;
  EGLSurface draw_, read_;
};

}  // namespace lapnav::render
