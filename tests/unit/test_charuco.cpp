// ChArUco boards: the pattern syntax, the simulator's board is OpenCV's own drawing
// of it, and its corners are found where the truth puts them, in whole and in partial views,
// and calibrate the camera.
#include <gtest/gtest.h>

#include <opencv2/aruco/charuco.hpp>

#include <random>

#include "calibration_checks.hpp"
#include "lapnav/core/calib/camera_calibration.hpp"
#include "lapnav/core/calib/charuco.hpp"
#include "lapnav/core/calib/target_detection.hpp"
#include "lapnav/sim/calibration_scenes.hpp"
#include "lapnav/sim/calibration_target.hpp"

namespace lapnav::core::calib {
namespace {

TEST(Charuco, PatternsAreParsedOrRefusedWithTheReason) {
  ASSERT_TRUE(charuco_available());
  auto p = parse_pattern("charuco:7x5:30:22");
  ASSERT_TRUE(p.ok()) << p.error().message;
  EXPECT_EQ(p.value().kind, PatternKind::charuco);
  EXPECT_EQ(p.value().dictionary, cv::aruco::DICT_5X5_100);
  EXPECT_EQ(describe(p.value()), "charuco:7x5:30:22:5X5_100");
  EXPECT_EQ(pattern_points_mm(p.value()).size(), 24u);  // (7 - 1) x (5 - 1) inner corners
  auto q = parse_pattern("charuco:11x8:15:11:6X6_250");
  ASSERT_TRUE(q.ok());
  EXPECT_EQ(q.value().dictionary, cv::aruco::DICT_6X6_250);
  const std::pair<const char*, const char*> bad[] = {
      {"charuco:7x5:30",
       "--pattern charuco:7x5:30: expected charuco:COLSxROWS:SQUARE_MM:MARKER_MM[:DICT] such as "
       "charuco:7x5:30:22:5X5_100"},
      {"charuco:7x5:30:30",
       "--pattern charuco:7x5:30:30: the marker must be smaller than the square, both positive mm"},
      {"charuco:7x5:30:22:5X5_99",
       "--pattern charuco:7x5:30:22:5X5_99: the dictionary must be one of OpenCV's NXN_M, N 4 to 7, M 50, 100, 250 or "
       "1000 (e.g. 5X5_100)"},
      {"charuco:20x20:10:7:4X4_50",
       "--pattern charuco:20x20:10:7:4X4_50: 200 markers, more than the 50 of dictionary 4X4_50"},
      {"charuco:2x5:30:22", "--pattern charuco:2x5:30:22: between 3 and 100 squares per row and column"},
  };
  for (const auto& [text, why] : bad) {
    auto r = parse_pattern(text);
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_EQ(r.error().message, why);
  }
}

TEST(Charuco, TheSimulatedBoardIsOpenCVsDrawingOfIt) {
  for (const char* spec : {"charuco:7x5:30:22", "charuco:6x4:20:15:4X4_50", "charuco:5x7:24:16:6X6_250"}) {
    const Pattern p = parse_pattern(spec).value();
    const auto ours = charuco_artwork(p);
    ASSERT_TRUE(ours.ok());
    const auto board = cv::aruco::CharucoBoard::create(p.cols, p.rows, static_cast<float>(p.spacing_mm),
                                                       static_cast<float>(p.marker_mm),
                                                       cv::aruco::getPredefinedDictionary(p.dictionary));
    constexpr double kPxPerMm = 10;
    cv::Mat drawn;
    board->draw(cv::Size(static_cast<int>(p.cols * p.spacing_mm * kPxPerMm),
                         static_cast<int>(p.rows * p.spacing_mm * kPxPerMm)),
                drawn, 0, 1);
    // Sampled at the centre of every marker cell and square: where both drawings are unambiguous.
    const int bits = ours.value().markers.front().cols;
    const double cell = p.marker_mm / bits, inset = 0.5 * (p.spacing_mm - p.marker_mm);
    int compared = 0, differing = 0;
    for (int j = 0; j < p.rows; ++j)
      for (int i = 0; i < p.cols; ++i)
        for (int v = -1; v <= bits; ++v)
          for (int u = -1; u <= bits; ++u) {
            // u, v = -1 and bits: the square's white rim around its marker (or the black square).
            const double x = i * p.spacing_mm + (u < 0       ? 0.5 * inset
                                                 : u == bits ? p.spacing_mm - 0.5 * inset
                                                             : inset + (u + 0.5) * cell);
            const double y = j * p.spacing_mm + (v < 0       ? 0.5 * inset
                                                 : v == bits ? p.spacing_mm - 0.5 * inset
                                                             : inset + (v + 0.5) * cell);
            const bool theirs =
                drawn.at<std::uint8_t>(static_cast<int>(y * kPxPerMm), static_cast<int>(x * kPxPerMm)) < 128;
            ++compared;
            differing += theirs != charuco_black(ours.value(), x, y) ? 1 : 0;
          }
    EXPECT_EQ(differing, 0) << spec << ": " << differing << " of " << compared;
  }
}

// The worst distance of the detected corners from their true pixels.
double worst_error_px(const Detection& d, const sim::CalibrationTarget& target, const CameraModel& camera) {
  const auto truth = sim::target_points_px(target, camera);
  double worst = 0;
  for (std::size_t i = 0; i < d.ids.size(); ++i)
    worst = std::max(worst, (d.image_px[i] - truth[static_cast<std::size_t>(d.ids[i])]).norm());
  return worst;
}

TEST(Charuco, CornersAreFoundWhereTheTruthPutsThemInWholeAndPartialViews) {
  const CameraModel camera = sim::default_sim_camera(720, 576);
  sim::CalibrationTarget target = sim::default_sim_charuco();
  target.supersample = 4;  // 16 x 16 samples on edges: the small refinement windows see the rendering's quantisation
  auto whole = detect_pattern(testing::rendered_grey(target, camera), target.pattern);
  ASSERT_TRUE(whole.ok()) << whole.error().message;
  EXPECT_EQ(whole.value().ids.size(), 24u);
  EXPECT_LT(worst_error_px(whole.value(), target, camera), 0.1);
  // Half the board beyond the image's left edge: what a laparoscope at close range sees.
  target.T_camera_target.translation_mm.x() -= 170;
  const cv::Mat part_image = testing::rendered_grey(target, camera);
  auto part = detect_pattern(part_image, target.pattern);
  ASSERT_TRUE(part.ok()) << part.error().message;
  EXPECT_GE(part.value().ids.size(), 8u);
  EXPECT_LT(part.value().ids.size(), 20u);
  EXPECT_LT(worst_error_px(part.value(), target, camera), 0.1);
  auto chessboard = detect_pattern(part_image, Pattern{PatternKind::chessboard, 6, 4, 30});
  EXPECT_FALSE(chessboard.ok());  // a plain chessboard must be seen whole
  // A view with one row of corners or none is refused with the reason.
  target.T_camera_target.translation_mm.x() -= 200;
  auto gone = detect_pattern(testing::rendered_grey(target, camera), target.pattern);
  ASSERT_FALSE(gone.ok());
  EXPECT_EQ(gone.error().kind, ErrorKind::not_found);
}

TEST(Charuco, PartialViewsCalibrateTheCamera) {
  const CameraModel truth = sim::default_sim_camera(360, 288);
  sim::CalibrationTarget target = sim::default_sim_charuco();
  target.supersample = 3;
  std::mt19937 rng(5);
  std::vector<TargetView> views;
  std::size_t partial = 0;
  for (int i = 0; i < 60 && views.size() < 8; ++i) {
    // Closer than the board fits, so most views are partial.
    target.T_camera_target = sim::random_target_pose(rng, target.pattern, 40, 1.2);
    target.T_camera_target.translation_mm.z() -= 60;
    if (target.T_camera_target.translation_mm.z() < 150) continue;
    auto d = detect_pattern(testing::rendered_grey(target, truth), target.pattern);
    if (!d) continue;
    // Squares of 25-35 px leave a white rim of 4 px between corner and marker: a 5 x 5 window.
    EXPECT_LT(worst_error_px(d.value(), target, truth), 0.25);
    partial += d.value().ids.size() < 24 ? 1 : 0;
    views.push_back({"view" + std::to_string(i), d.value().image_px, target_points_mm(target.pattern, d.value())});
  }
  ASSERT_EQ(views.size(), 8u);
  EXPECT_GE(partial, 4u);
  auto c = calibrate_camera(views, 360, 288);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_LT(c.value().rms_px, 0.12);
  const std::map<std::string, double> t{
      {"fx", truth.fx}, {"fy", truth.fy}, {"cx", truth.cx}, {"cy", truth.cy}, {"k1", truth.k1}};
  for (const auto& [name, value] : t) {
    const auto& p = c.value().parameter(name);
    EXPECT_LT(std::abs(p.value - value), 4 * p.sd) << name << " = " << p.value << " +- " << p.sd;
  }
}

}  // namespace
}  // namespace lapnav::core::calib
