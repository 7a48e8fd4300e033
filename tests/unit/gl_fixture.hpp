#pragma once
// The GL tests' context: one headless GL ES 3 context for the test process, made current once
// and never terminated, because Mesa 22.3 leaks two small blocks inside the driver that
// eglTerminate unloads, which LeakSanitizer would report against the test. llvmpipe draws on
// the test's own thread (LP_NUM_THREADS=0), so the sanitizers see all of its work.
#include <gtest/gtest.h>

#include <cstdlib>

#include "lapnav/render/egl_context.hpp"

namespace lapnav::render {

class GlTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (context_) return;
    ::setenv("LP_NUM_THREADS", "0", 0);
    auto c = EglContext::create_headless();
    ASSERT_TRUE(c) << c.error().message;
    context_ = c.value().release();
  }
  static inline EglContext* context_ = nullptr;
};

}  // namespace lapnav::render
