#pragma once
// What the EGL backends share: errors that name EGL's code, extension lookup.
#include <EGL/egl.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "lapnav/core/result.hpp"

namespace lapnav::render::detail {

inline core::Error egl_error(const std::string& what) {
  char code[16];
  std::snprintf(code, sizeof code, "0x%04x", static_cast<unsigned>(eglGetError()));
  return core::Error{core::ErrorKind::unsupported, "EGL: " + what + " (error " + code + ")"};
}

// Whether the space-separated `list` holds `name`.
inline bool has_extension(const char* list, const char* name) {
  if (!list) return false;
  const std::size_t n = std::strlen(name);
  for (const char* p = std::strstr(list, name); p; p = std::strstr(p + 1, name))
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  return false;
}

// A process has one EGLDisplay per platform and native display, shared by every context made
// on it, and eglTerminate ends it for all of them. So the contexts count its users: the display
// is initialised by the first (false: it would not) and, when asked (a window's, whose X
// connection closes), terminated with the last.
bool initialise_display(EGLDisplay display);
void release_display(EGLDisplay display, bool terminate_when_unused);

// Closes a window and its X display (x11_window.cpp).
void close_x11_window(void* display, unsigned long window);

}  // namespace lapnav::render::detail
