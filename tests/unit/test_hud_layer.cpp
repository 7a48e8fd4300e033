// The HUD (render/hud_layer.hpp): its texts, its layout against FreeType's own metrics, the ink
// where the layout says, and the banner exactly when the overlay is hidden.
#include "lapnav/render/hud_layer.hpp"

#include <ft2build.h>
#include FT_FREETYPE_H

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "counted_new.hpp"
#include "gl_fixture.hpp"
#include "lapnav/render/render_target.hpp"
#include "lapnav/render/scene.hpp"

namespace lapnav::render {
namespace {

constexpr std::uint32_t W = 320, H = 120;

TEST(HudText, StatusLineAndBannerSayWhatIsKnown) {
  HudState s;
  s.tracking = "tracking ok";
  s.pose_age_ms = 12.4;
  s.fre_mm = 1.234;
  s.frames_per_second = 24.96;
  s.latency_ms = 48.6;
  s.overlay_shown = true;
  EXPECT_EQ(hud_status_line(s), "tracking ok  pose 12 ms  FRE 1.23 mm  25.0 fps  latency 49 ms");
  EXPECT_EQ(hud_banner(s), "");
  s.tip_nearest = "portal vein";
  s.tip_distance_mm = 4.26;
  EXPECT_EQ(hud_status_fields(s).back(), "tip 4.3 mm from portal vein");
  HudState unknown;
  unknown.fre_mm = std::numeric_limits<double>::infinity();
  EXPECT_EQ(hud_status_line(unknown), "no tracker  pose --  FRE --  -- fps  latency --");
  EXPECT_EQ(hud_banner(unknown), "OVERLAY HIDDEN: overlay hidden");
  unknown.hidden_because = "pose 180 ms old (limit 100 ms)";
  EXPECT_EQ(hud_banner(unknown), "OVERLAY HIDDEN: pose 180 ms old (limit 100 ms)");
  EXPECT_EQ(hud_warning(unknown), "");
  unknown.warning = "camera sensor noise 2.4x its specification";
  EXPECT_EQ(hud_warning(unknown), "WARNING: camera sensor noise 2.4x its specification");
}

class Hud : public GlTest {
 protected:
  static HudLayer make() {
    auto hud = HudLayer::create({}, W, H);
    EXPECT_TRUE(hud) << hud.error().message;
    return std::move(hud.value());
  }
  static std::vector<std::uint8_t> drawn(const std::function<void()>& draw) {
    auto target = RenderTarget::create(W, H);
    EXPECT_TRUE(target);
    target.value().bind();
    glClearColor(0, 0, 0, 1);
    glClear(GL_COLOR_BUFFER_BIT);
    draw();
    return target.value().read_rgba8();
  }
};

struct Ink {
  int left = 1 << 20, top = 1 << 20, right = -1, bottom = -1;  // right and bottom exclusive
  std::size_t pixels = 0;
};
Ink ink(const std::vector<std::uint8_t>& rgba, int y0 = 0, int y1 = H, bool white_only = false) {
  Ink k;
  for (int y = y0; y < y1; ++y)
    for (int x = 0; x < static_cast<int>(W); ++x) {
      const std::uint8_t* p = &rgba[4 * (static_cast<std::size_t>(y) * W + static_cast<std::size_t>(x))];
      const bool lit = white_only ? p[1] > 60 && p[2] > 60 : p[0] > 0 || p[1] > 0 || p[2] > 0;
      if (!lit) continue;
      k.left = std::min(k.left, x), k.right = std::max(k.right, x + 1);
      k.top = std::min(k.top, y), k.bottom = std::max(k.bottom, y + 1);
      ++k.pixels;
    }
  return k;
}

TEST_F(Hud, LayoutIsFreeTypesAdvancesAndTheInkLiesInItsBox) {
  const HudLayer hud = make();
  const std::string text = "FRE 1.23 mm";
  // FreeType's advances for the same font and size, summed here.
  FT_Library library = nullptr;
  ASSERT_EQ(FT_Init_FreeType(&library), 0);
  FT_Face face = nullptr;
  ASSERT_EQ(FT_New_Face(library, HudFont{}.path.c_str(), 0, &face), 0);
  FT_Set_Pixel_Sizes(face, 0, static_cast<FT_UInt>(HudFont{}.pixel_height));
  double advance = 0;
  for (const char c : text) {
    FT_Load_Char(face, static_cast<FT_ULong>(c), FT_LOAD_DEFAULT);
    advance += static_cast<double>(face->glyph->advance.x) / 64;
  }
  FT_Done_Face(face);
  FT_Done_FreeType(library);
  const TextBox box = hud.measure(text);
  EXPECT_DOUBLE_EQ(box.advance, advance);
  EXPECT_GT(box.right - box.left, 0.8 * advance);
  // Drawn at (20, 50): every lit pixel inside the box there, and the ink reaching its edges.
  const Ink k = ink(drawn([&] { hud.draw_text(text, 20, 50, {1, 1, 1, 1}); }));
  EXPECT_GT(k.pixels, 100u);
  EXPECT_EQ(k.left, 20 + static_cast<int>(box.left));
  EXPECT_EQ(k.right, 20 + static_cast<int>(box.right));
  EXPECT_EQ(k.top, 50 + static_cast<int>(box.top));
  EXPECT_EQ(k.bottom, 50 + static_cast<int>(box.bottom));
  // Outside printable ASCII is '?'.
  EXPECT_DOUBLE_EQ(hud.measure("\x01\xc3").advance, hud.measure("??").advance);
}

TEST_F(Hud, BannerExactlyWhenTheOverlayIsHidden) {
  const HudLayer hud = make();
  HudState s;
  s.overlay_shown = true;
  const std::vector<std::uint8_t> shown = drawn([&] { hud.draw(s); });
  s.overlay_shown = false;
  s.hidden_because = "pose 180 ms old";
  const std::vector<std::uint8_t> hidden = drawn([&] { hud.draw(s); });
  // Each band: its lines (wrapped to the width less two 4-pixel margins) and the margins.
  const auto band_of = [&](const std::string& text) {
    return static_cast<int>(hud.wrap(text, W - 8).size()) * hud.line_height() + 8;
  };
  const int band = band_of(hud_banner(s)),
            status_band = static_cast<int>(hud.wrap(hud_status_fields(s), "  ", W - 8).size()) * hud.line_height() + 8;
  const auto red = [&](const std::vector<std::uint8_t>& rgba, int y) {
    std::size_t n = 0;
    for (std::uint32_t x = 0; x < W; ++x) {
      const std::uint8_t* p = &rgba[4 * (static_cast<std::size_t>(y) * W + x)];
      n += p[0] > 180 && p[1] < 30 && p[2] < 30;
    }
    return n;
  };
  EXPECT_EQ(red(shown, 1), 0u);
  EXPECT_EQ(red(hidden, 1), W);  // the banner's top row, above its text
  EXPECT_EQ(red(hidden, band + 2), 0u);
  // Its first line is centred.
  const Ink text = ink(hidden, 0, 4 + hud.line_height(), true);
  EXPECT_GT(text.pixels, 100u);
  EXPECT_NEAR((text.left + text.right) / 2.0, W / 2.0, 4);
  // The status line is along the bottom, on its dark band, in both.
  EXPECT_GT(ink(shown, static_cast<int>(H) - status_band, H, true).pixels, 100u);
  EXPECT_EQ(ink(shown, 0, static_cast<int>(H) - status_band).pixels, 0u);
}

TEST_F(Hud, AWarningIsAnAmberBandUnderTheBannerOrAtTheTop) {
  const HudLayer hud = make();
  const auto band_of = [&](const std::string& text) {
    return static_cast<int>(hud.wrap(text, W - 8).size()) * hud.line_height() + 8;
  };
  const auto count = [&](const std::vector<std::uint8_t>& rgba, int y, bool amber) {
    std::size_t n = 0;
    for (std::uint32_t x = 0; x < W; ++x) {
      const std::uint8_t* p = &rgba[4 * (static_cast<std::size_t>(y) * W + x)];
      n += amber ? p[0] > 240 && p[1] > 170 && p[1] < 210 && p[2] < 30 : p[0] > 180 && p[1] < 30 && p[2] < 30;
    }
    return n;
  };
  HudState s;
  s.overlay_shown = true;
  s.warning = "camera sensor noise 2.4x its specification";
  const std::vector<std::uint8_t> shown = drawn([&] { hud.draw(s); });
  const int warning_band = band_of(hud_warning(s));
  EXPECT_EQ(count(shown, 1, true), W);
  EXPECT_EQ(count(shown, warning_band - 1, true), W);
  EXPECT_EQ(count(shown, warning_band + 1, true), 0u);
  EXPECT_EQ(count(shown, 1, false), 0u);
  // Its text is black on the amber: dark pixels inside the band's text rows.
  std::size_t dark = 0;
  for (int y = 4; y < warning_band - 4; ++y)
    for (std::uint32_t x = 0; x < W; ++x) dark += shown[4 * (static_cast<std::size_t>(y) * W + x)] < 100;
  EXPECT_GT(dark, 50u);
  s.overlay_shown = false;
  s.hidden_because = "pose 180 ms old";
  const std::vector<std::uint8_t> hidden = drawn([&] { hud.draw(s); });
  const int banner = band_of(hud_banner(s));
  EXPECT_EQ(count(hidden, 1, false), W);
  EXPECT_EQ(count(hidden, banner + 1, true), W);
  EXPECT_EQ(count(hidden, banner + warning_band - 1, true), W);
  EXPECT_EQ(count(hidden, banner + warning_band + 1, true), 0u);
}

TEST_F(Hud, ALongReasonWrapsAndIsNeverCutOff) {
  const HudLayer hud = make();
  const std::string reason = "camera sensor partially out of the field volume, and the hand-eye calibration is missing";
  const std::vector<std::string> lines = hud.wrap("OVERLAY HIDDEN: " + reason, W - 8);
  ASSERT_GT(lines.size(), 1u);
  std::string joined;
  for (const auto& l : lines) {
    EXPECT_LE(hud.measure(l).advance, W - 8) << l;
    joined += (joined.empty() ? "" : " ") + l;
  }
  EXPECT_EQ(joined, "OVERLAY HIDDEN: " + reason);
  HudState s;
  s.hidden_because = reason;
  const std::vector<std::uint8_t> hidden = drawn([&] { hud.draw(s); });
  // The red band holds every line: its last red row is below the last line's text.
  int last_red_row = 0;
  for (int y = 0; y < static_cast<int>(H); ++y) {
    const std::uint8_t* p = &hidden[4 * (static_cast<std::size_t>(y) * W)];
    if (p[0] > 180 && p[1] < 30) last_red_row = y;
  }
  EXPECT_EQ(last_red_row + 1,
            static_cast<int>(lines.size()) * hud.line_height() + 8);  // the lines and two 4-pixel margins
}

TEST_F(Hud, AFrameOnceDrawnAllocatesNothing) {
  const HudLayer hud = make();
  HudState s;
  s.tracking = "pose stale";
  s.hidden_because = "the camera's sensor pose is too old for this frame (180 ms, limit 100 ms)";
  s.tip_nearest = "portal vein";
  s.warning = "camera sensor noise 2.4x its specification: metal near the field, or the field's edge?";
  const auto frame = [&] {
    hud.draw(s);
    hud.draw_line({10, 10}, {80, 40}, 4, {1, 1, 1, 1});
    hud.draw_disc({60, 60}, 5, {1, 0, 0, 1});
  };
  (void)drawn(frame);  // the first: GL's programs and buffers
  std::size_t during = 1;
  for (const double ms : {181.0, 9.0, 12345.6}) {  // other numbers, other lengths
    s.pose_age_ms = s.latency_ms = s.tip_distance_mm = ms;
    s.frames_per_second = ms / 7;
    (void)drawn([&] {
      const std::size_t before = testing::new_calls();
      frame();
      during = testing::new_calls() - before;
    });
    EXPECT_EQ(during, 0u) << ms;
  }
  const std::size_t before = testing::new_calls();
  (void)hud_status_line(s);  // the count sees allocations: the texts for tests do allocate
  EXPECT_GT(testing::new_calls(), before);
}

TEST_F(Hud, SceneShowsTheBannerWheneverItHadNoPose) {
  core::CameraModel c;
  c.width = W, c.height = H, c.fx = c.fy = 200, c.cx = 159.5, c.cy = 59.5;
  SceneLayers layers;
  layers.hud = HudFont{};
  auto scene = SceneRenderer::create(c, layers);
  ASSERT_TRUE(scene);
  HudState s;
  s.overlay_shown = true;  // the caller thinks so, but there is no pose
  const std::vector<std::uint8_t> without = drawn([&] { scene.value().draw(std::nullopt, s); });
  const std::vector<std::uint8_t> with = drawn([&] { scene.value().draw(core::Pose{}, s); });
  const std::uint8_t* corner = &without[4 * 2];
  EXPECT_GT(corner[0], 180);  // red
  EXPECT_LT(corner[1], 30);
  EXPECT_LT(with[4 * 2], 30);
}

TEST_F(Hud, MissingFontIsNamed) {
  HudFont font;
  font.path = "/nonexistent/font.ttf";
  const auto hud = HudLayer::create(font, W, H);
  ASSERT_FALSE(hud);
  EXPECT_NE(hud.error().message.find("/nonexistent/font.ttf: is not a font FreeType reads"), std::string::npos)
      << hud.error().message;
  font = HudFont{};
  font.pixel_height = 2;
  EXPECT_FALSE(HudLayer::create(font, W, H));
}

}  // namespace
}  // namespace lapnav::render
