#pragma once
// A GL ES 3 context through EGL (issue 7; DESIGN.md render/). Headless: Mesa's surfaceless
// platform (EGL_MESA_platform_surfaceless), which draws into framebuffer objects only; where
// a driver lacks it, a 1x1 pbuffer on the default display. Tests, CI and the simulator use
// these (Mesa llvmpipe here). The unit's monitor (GBM/KMS) and desktop windows are the
// renderer issue's other backends and are not built yet.
#include <EGL/egl.h>

#include <memory>
#include <string>

#include "lapnav/core/result.hpp"

namespace lapnav::render {

class EglContext {
 public:
  // Creates the context and makes it current on this thread; the reason when it cannot.
  static core::Result<std::unique_ptr<EglContext>> create_headless();
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  const std::string& description() const { return description_; }  // platform, GL_RENDERER, GL_VERSION

 private:
  EglContext() = default;
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
  EGLSurface surface_ = EGL_NO_SURFACE;
  std::string description_;
};

}  // namespace lapnav::render
