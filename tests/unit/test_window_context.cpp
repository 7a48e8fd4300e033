// The X11 window backend (render/egl_context.hpp) on a real X server: Xvfb (Debian's xvfb,
// which scripts/setup-debian installs), started for the test on a display it picks. What is
// drawn and presented is read back from the X server's copy of the window, so the frame really
// went through EGL's window surface and eglSwapBuffers.
#include <GLES3/gl3.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdlib>
#include <string>

#include "lapnav/render/egl_context.hpp"

// Last: Xlib's macros (None, Status, Bool) would break the headers above.
#include <X11/Xlib.h>
#include <X11/Xutil.h>

namespace lapnav::render {
namespace {

// An Xvfb of its own: -displayfd makes it choose a free display and say which when ready.
class Xvfb {
 public:
  Xvfb() {
    int fds[2];
    if (::pipe(fds) != 0) return;
    pid_ = ::fork();
    if (pid_ == 0) {
      ::close(fds[0]);
      const std::string fd = std::to_string(fds[1]);
      ::execl("/usr/bin/Xvfb", "Xvfb", "-displayfd", fd.c_str(), "-screen", "0", "320x240x24", "-nolisten", "tcp",
              nullptr);
      ::_exit(127);
    }
    ::close(fds[1]);
    // The number, then a newline in a write of its own: read up to the newline, or the server
    // would find the pipe closed and stop.
    std::string number;
    for (char c = 0; ::read(fds[0], &c, 1) == 1 && c != '\n';) number += c;
    ::close(fds[0]);
    if (!number.empty()) display_ = ":" + number;
  }
  ~Xvfb() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  const std::string& display() const { return display_; }

 private:
  pid_t pid_ = -1;
  std::string display_;
};

TEST(X11Window, WithoutADisplayTheBackendSaysWhy) {
  ::unsetenv("DISPLAY");
  const auto c = EglContext::create_x11_window(64, 48, "lapnav");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().message, "X11 window: DISPLAY is not set: there is no X display to open");
  ::setenv("DISPLAY", ":987", 1);  // nobody there
  const auto nobody = EglContext::create_x11_window(64, 48, "lapnav");
  ASSERT_FALSE(nobody);
  EXPECT_EQ(nobody.error().message, "X11 window: cannot open the X display :987");
}

// Made first and never terminated: it keeps Mesa's driver loaded when the window's display is
// terminated, which would otherwise unload it with two small blocks LeakSanitizer then reports
// (as gl_fixture.hpp explains). Then: a headless context has no window to show.
EglContext* const kept_headless = [] {
  auto c = EglContext::create_headless();
  return c ? c.value().release() : nullptr;
}();

TEST(X11Window, PresentedFrameIsWhatTheServerShows) {
  ASSERT_EQ(::access("/usr/bin/Xvfb", X_OK), 0) << "needs Xvfb (scripts/setup-debian installs xvfb)";
  const Xvfb server;
  ASSERT_FALSE(server.display().empty()) << "Xvfb did not start";
  ::setenv("DISPLAY", server.display().c_str(), 1);
  auto c = EglContext::create_x11_window(160, 120, "lapnav test");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_NE(c.value()->description().find("EGL X11 window on " + server.display()), std::string::npos)
      << c.value()->description();
  // Blue-grey everywhere, and an orange box at the top left (GL's scissor counts from the bottom).
  glViewport(0, 0, 160, 120);
  glClearColor(0.2f, 0.4f, 0.6f, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  glEnable(GL_SCISSOR_TEST);
  glScissor(10, 120 - 10 - 20, 30, 20);
  glClearColor(1, 0.5f, 0, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  glDisable(GL_SCISSOR_TEST);
  ASSERT_TRUE(c.value()->present());
  glFinish();

  Display* x = XOpenDisplay(server.display().c_str());
  ASSERT_NE(x, nullptr);
  XSync(x, False);
  XImage* image = XGetImage(x, c.value()->x11_window(), 0, 0, 160, 120, AllPlanes, ZPixmap);
  ASSERT_NE(image, nullptr);
  const auto rgb = [&](int px, int py) {
    const unsigned long p = XGetPixel(image, px, py);
    return std::array<long, 3>{static_cast<long>((p >> 16) & 0xff), static_cast<long>((p >> 8) & 0xff),
                               static_cast<long>(p & 0xff)};
  };
  const auto near = [](std::array<long, 3> a, std::array<long, 3> b) {
    for (int i = 0; i < 3; ++i)
      if (std::labs(a[static_cast<std::size_t>(i)] - b[static_cast<std::size_t>(i)]) > 1) return false;
    return true;
  };
  EXPECT_TRUE(near(rgb(100, 80), {51, 102, 153}));
  EXPECT_TRUE(near(rgb(20, 15), {255, 128, 0}));   // the box, top left as the window shows it
  EXPECT_TRUE(near(rgb(45, 15), {51, 102, 153}));  // just right of it
  XDestroyImage(image);
  XCloseDisplay(x);
  c.value().reset();
  // A headless context has no window to show.
  ASSERT_TRUE(kept_headless);
  EXPECT_FALSE(kept_headless->present());
}

}  // namespace
}  // namespace lapnav::render
