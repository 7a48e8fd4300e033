// Camera calibration (thesis sec. 4.3.1) against ground truth: simulated detections
// from known poses through a known lens recover it within the reported uncertainty, and that
// uncertainty is honest (it matches the spread over repeated noisy trials); views rendered by
// the simulated target and found by the detector do the same; strong barrel distortion is fitted
// by the rational model; bad view sets are refused or warned about by name; and the real data
// sets reproduce their stated results.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>

#include "calibration_checks.hpp"
#include "lapnav/core/calib/camera_calibration.hpp"
#include "lapnav/core/calib/opencv_conversions.hpp"
#include "lapnav/core/calib/target_detection.hpp"
#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/sim/calibration_scenes.hpp"
#include "lapnav/sim/calibration_target.hpp"

namespace lapnav::core::calib {
namespace {

double truth_of(const CameraModel& c, const std::string& name) {
  const std::map<std::string, double> m{{"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy},
                                        {"k1", c.k1}, {"k2", c.k2}, {"p1", c.p1}, {"p2", c.p2},
                                        {"k3", c.k3}, {"k4", c.k4}, {"k5", c.k5}, {"k6", c.k6}};
  return m.at(name);
}

TEST(CameraCalibration, RecoversTheTrueLensWithinItsReportedUncertainty) {
  const CameraModel truth = sim::default_sim_camera(720, 576);
  const Pattern board;  // 9 x 6, 20 mm
  auto c = calibrate_camera(sim::simulated_target_views(truth, board, 15, 0.1, 7), 720, 576);
  ASSERT_TRUE(c.ok()) << c.error().message;
  // OpenCV's RMS is of the 2-D error: sqrt(2) times the noise put in on each axis.
  EXPECT_NEAR(c.value().rms_px, 0.1 * std::numbers::sqrt2, 0.015);
  for (const auto& p : c.value().parameters) {
    EXPECT_GT(p.sd, 0) << p.name;
    EXPECT_LT(std::abs(p.value - truth_of(truth, p.name)), 3.5 * p.sd) << p.name << " = " << p.value << " +- " << p.sd;
  }
  EXPECT_LT(c.value().parameter("fx").sd, 0.005 * truth.fx);
  EXPECT_TRUE(c.value().warnings.empty()) << c.value().warnings.front();
  ASSERT_EQ(c.value().view_rms_px.size(), 15u);
  ASSERT_EQ(c.value().T_camera_target.size(), 15u);
}

TEST(CameraCalibration, ReportedUncertaintyMatchesTheSpreadOverTrials) {
  const CameraModel truth = sim::default_sim_camera(720, 576);
  const Pattern board;
  constexpr int kTrials = 24;
  testing::Spread spread;
  for (int t = 0; t < kTrials; ++t) {
    auto c =
        calibrate_camera(sim::simulated_target_views(truth, board, 12, 0.2, 100 + static_cast<unsigned>(t)), 720, 576);
    ASSERT_TRUE(c.ok());
    for (const auto& p : c.value().parameters) {
      spread.add(p.name, p.value - truth_of(truth, p.name), p.sd);
    }
  }
  testing::expect_honest(spread, 0.6, 1.6);
}

TEST(CameraCalibration, RenderedViewsThroughTheDetectorRecoverTheLens) {
  const CameraModel truth = sim::default_sim_camera(360, 288);
  sim::CalibrationTarget target;
  target.supersample = 3;
  std::mt19937 rng(3);
  std::vector<TargetView> views;
  for (int i = 0; i < 40 && views.size() < 6; ++i) {
    target.T_camera_target = sim::random_target_pose(rng, target.pattern, 40, 0.8);
    bool inside = true;
    for (const auto& px : sim::target_points_px(target, truth))
      inside = inside && px.x() > 12 && px.y() > 12 && px.x() < 348 && px.y() < 276;
    if (!inside) continue;
    auto d = detect_pattern(testing::rendered_grey(target, truth), target.pattern);
    ASSERT_TRUE(d.ok()) << d.error().message;
    EXPECT_LT(*d.value().edge_width_px, 0.25 * *d.value().square_px);
    views.push_back({"render" + std::to_string(i), d.value().image_px, pattern_points_mm(target.pattern)});
  }
  ASSERT_EQ(views.size(), 6u);
  auto c = calibrate_camera(views, 360, 288);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_LT(c.value().rms_px, 0.12);
  for (const auto& name : {"fx", "fy", "cx", "cy", "k1"}) {
    const auto& p = c.value().parameter(name);
    EXPECT_LT(std::abs(p.value - truth_of(truth, name)), 4 * p.sd) << name << " = " << p.value << " +- " << p.sd;
  }
  EXPECT_NEAR(c.value().camera.fx, truth.fx, 0.01 * truth.fx);
}

// How well a calibrated lens explains views it was not fitted to: each view's pose is found
// by solvePnP with the fitted intrinsics, and the RMS 2-D reprojection error is returned.
double held_out_rms_px(const CameraModel& fitted, const std::vector<TargetView>& views) {
  const cv::Matx33d k = camera_matrix(fitted);
  const std::vector<double> d = distortion_vector(fitted);
  double sum2 = 0;
  std::size_t n = 0;
  for (const auto& v : views) {
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image, projected;
    for (std::size_t i = 0; i < v.image_px.size(); ++i) {
      object.emplace_back(v.target_mm[i].x(), v.target_mm[i].y(), 0);
      image.emplace_back(v.image_px[i].x(), v.image_px[i].y());
    }
    cv::Vec3d r, t;
    cv::solvePnP(object, image, k, d, r, t, false, cv::SOLVEPNP_ITERATIVE);
    cv::projectPoints(object, r, t, k, d, projected);
    for (std::size_t i = 0; i < image.size(); ++i, ++n) sum2 += std::pow(cv::norm(image[i] - projected[i]), 2);
  }
  return std::sqrt(sum2 / static_cast<double>(n));
}

TEST(CameraCalibration, StrongBarrelDistortionIsFittedByTheRationalModel) {
  CameraModel wide = sim::default_sim_camera(720, 576);
  wide.fx = wide.fy = 0.45 * 720;  // a wide-angle laparoscope: Fitzgibbon's division model
  wide.k1 = wide.k2 = wide.k3 = 0;
  wide.k4 = 0.9, wide.k5 = 0.1;
  const Pattern board;
  auto views = sim::simulated_target_views(wide, board, 18, 0.1, 11, 45, 1.3);
  const std::vector<TargetView> held_out(views.end() - 3, views.end());
  views.resize(15);
  auto rational = calibrate_camera(views, 720, 576, {.model = LensModel::rational});
  ASSERT_TRUE(rational.ok()) << rational.error().message;
  const double noise_rms = 0.1 * std::numbers::sqrt2;
  EXPECT_LT(rational.value().rms_px, noise_rms + 0.015);
  EXPECT_LT(held_out_rms_px(rational.value().camera, held_out), noise_rms + 0.03);
  auto standard = calibrate_camera(views, 720, 576);
  ASSERT_TRUE(standard.ok());
  std::printf("rational %.3f px (held out %.3f), standard %.3f px (held out %.3f)\n", rational.value().rms_px,
              held_out_rms_px(rational.value().camera, held_out), standard.value().rms_px,
              held_out_rms_px(standard.value().camera, held_out));
  // Within the field the views reach, the polynomial follows this lens about as well.
  EXPECT_LT(held_out_rms_px(standard.value().camera, held_out), noise_rms + 0.03);
}

TEST(CameraCalibration, ALensThatFoldsOverWherePatternWasSeenIsFound) {
  CameraModel folding = sim::default_sim_camera(720, 576);
  folding.k1 = -0.6, folding.k2 = 0;  // r (1 - 0.6 r^2) peaks at 0.50: the image's corners (0.72) have no inverse
  const std::vector<int> everywhere(48, 1), centre_only = [] {
    std::vector<int> c(48, 0);
    c[2 * 8 + 3] = c[2 * 8 + 4] = c[3 * 8 + 3] = c[3 * 8 + 4] = 1;
    return c;
  }();
  EXPECT_GT(points_without_undistortion(folding, everywhere, 8, 6), 0);
  EXPECT_EQ(points_without_undistortion(folding, centre_only, 8, 6), 0);  // only where features were seen
  EXPECT_EQ(points_without_undistortion(sim::default_sim_camera(720, 576), everywhere, 8, 6), 0);
  // A rational fit to a wide lens: warned about exactly when its model folds where the
  // pattern was seen (this fit's coefficients trade against each other, and whether it puts
  // a pole inside the image depends on the last digits of the optimiser).
  CameraModel wide = sim::default_sim_camera(720, 576);
  wide.fx = wide.fy = 0.55 * 720;
  wide.k1 = -0.35, wide.k2 = 0.12, wide.k3 = -0.015, wide.k4 = 0.25, wide.k5 = 0.02;
  auto c = calibrate_camera(sim::simulated_target_views(wide, Pattern{}, 15, 0.1, 11, 45, 1.3), 720, 576,
                            {.model = LensModel::rational});
  ASSERT_TRUE(c.ok()) << c.error().message;
  const auto& w = c.value().warnings;
  const bool warned = std::any_of(w.begin(), w.end(), [](const std::string& s) {
    return s.find("have no undistortion: the fitted lens folds over") != std::string::npos;
  });
  EXPECT_EQ(warned, points_without_undistortion(c.value().camera, c.value().coverage, 8, 6) > 0);
}

TEST(CameraCalibration, BadViewSetsAreRefusedOrWarnedAboutByName) {
  const CameraModel truth = sim::default_sim_camera(720, 576);
  const Pattern board;
  auto two = calibrate_camera(sim::simulated_target_views(truth, board, 2, 0.1, 1), 720, 576);
  ASSERT_FALSE(two.ok());
  EXPECT_EQ(two.error().kind, ErrorKind::ill_conditioned);
  EXPECT_EQ(two.error().message, "calibration needs at least 3 views of the pattern, got 2");

  auto bad = sim::simulated_target_views(truth, board, 5, 0.1, 1);
  bad[3].image_px[7].x() = NAN;
  auto nan = calibrate_camera(bad, 720, 576);
  ASSERT_FALSE(nan.ok());
  EXPECT_EQ(nan.error().message, "view3: feature 7 is not a finite point on the target plane (z = 0)");

  // Few views, all nearly face-on and in the middle of the image.
  auto flat = calibrate_camera(sim::simulated_target_views(truth, board, 5, 0.1, 2, 4, 0.1), 720, 576);
  ASSERT_TRUE(flat.ok()) << flat.error().message;
  const auto& w = flat.value().warnings;
  auto has = [&](const std::string& start) {
    return std::any_of(w.begin(), w.end(), [&](const std::string& s) { return s.rfind(start, 0) == 0; });
  };
  EXPECT_TRUE(has("5 views: 10 or more"));
  EXPECT_TRUE(has("too little tilt"));
  EXPECT_TRUE(has("poor coverage"));

  // One view whose detections are off by a few pixels is named.
  auto views = sim::simulated_target_views(truth, board, 12, 0.1, 4);
  std::mt19937 rng(9);
  std::normal_distribution<double> big(0, 3.0);
  for (auto& p : views[6].image_px) p += Eigen::Vector2d(big(rng), big(rng));
  auto outlier = calibrate_camera(views, 720, 576);
  ASSERT_TRUE(outlier.ok());
  const auto& ow = outlier.value().warnings;
  EXPECT_TRUE(std::any_of(ow.begin(), ow.end(), [](const std::string& s) { return s.rfind("view6: ", 0) == 0; }));

  // Views of another pattern than the one declared do not fit one camera.
  auto mixed = sim::simulated_target_views(truth, board, 6, 0.1, 5);
  for (auto& x : mixed[2].target_mm) x *= 1.5;
  for (auto& x : mixed[4].target_mm) x *= 0.6;
  auto refused = calibrate_camera(mixed, 720, 576);
  if (refused.ok()) {
    EXPECT_FALSE(refused.value().warnings.empty());
  } else {
    EXPECT_EQ(refused.error().kind, ErrorKind::ill_conditioned);
  }
}

TEST(Pattern, ParsesTheCommandLineFormAndRefusesTheRest) {
  auto p = parse_pattern("chessboard:9x6:25");
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p.value().cols, 9);
  EXPECT_EQ(p.value().spacing_mm, 25);
  EXPECT_EQ(describe(p.value()), "chessboard:9x6:25");
  auto c = parse_pattern("circles:4x11:20");
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c.value().kind, PatternKind::asymmetric_circles);
  const auto pts = pattern_points_mm(c.value());
  EXPECT_EQ(pts[4], Eigen::Vector3d(20, 20, 0));  // row 1 is shifted by one spacing
  EXPECT_EQ(pts[5], Eigen::Vector3d(60, 20, 0));
  for (const auto* bad : {"chessboard", "chessboard:9x6", "charuco:9x6:25", "chessboard:9x6:-1", "chessboard:1x6:25",
                          "chessboard:7x7:25", "chessboard:9x6:25mm"})
    EXPECT_FALSE(parse_pattern(bad).ok()) << bad;
  EXPECT_EQ(parse_pattern("chessboard:7x7:25").error().message,
            "--pattern chessboard:7x7:25: a square chessboard has no defined orientation; use one with unequal sides");
}

TEST(TargetDetection, RefusesBlurredViewsAndSaysWhyNothingWasFound) {
  const CameraModel cam = sim::default_sim_camera(360, 288);
  sim::CalibrationTarget target = sim::default_sim_chessboard();
  std::vector<std::uint8_t> rgb;
  sim::render_target(target, cam, rgb);
  cv::Mat colour(288, 360, CV_8UC3, rgb.data()), grey, blurred;
  cv::cvtColor(colour, grey, cv::COLOR_RGB2GRAY);
  ASSERT_TRUE(detect_pattern(grey, target.pattern).ok());
  cv::GaussianBlur(grey, blurred, {0, 0}, 2.5);
  auto b = detect_pattern(blurred, target.pattern);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error().message.rfind("blurred: edges ", 0), 0u) << b.error().message;

  auto other = detect_pattern(grey, Pattern{.cols = 7, .rows = 5}, {});
  ASSERT_FALSE(other.ok());
  EXPECT_EQ(other.error().kind, ErrorKind::not_found);
  EXPECT_FALSE(detect_pattern(colour, target.pattern).ok());  // not grey
}

// --- the real data sets (../shared/data/calibration, SOURCES.md section 2) ---

const std::filesystem::path kData = LAPNAV_SHARED_DATA;

std::vector<Eigen::Vector3d> read_xyz(const std::filesystem::path& f) {
  std::ifstream in(f);
  std::vector<Eigen::Vector3d> out;
  double x, y, z;
  while (in >> x >> y >> z) out.emplace_back(x, y, z);
  return out;
}

std::vector<Eigen::Vector2d> read_uv(const std::filesystem::path& f) {
  std::ifstream in(f);
  std::vector<Eigen::Vector2d> out;
  double u, v;
  while (in >> u >> v) out.emplace_back(u, v);
  return out;
}

TEST(CameraCalibrationRealData, OpenCVsLeftChessboardSet) {
  const auto dir = kData / "calibration/opencv_left_chessboard_9x6";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << dir << " is absent";
  const Pattern board{.cols = 9, .rows = 6, .spacing_mm = 1};  // upstream states no square size
  std::vector<TargetView> views;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const cv::Mat grey = cv::imread(e.path().string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(grey.empty()) << e.path();
    auto d = detect_pattern(grey, board);
    ASSERT_TRUE(d.ok()) << e.path() << ": " << d.error().message;
    views.push_back({e.path().filename().string(), d.value().image_px, pattern_points_mm(board)});
  }
  ASSERT_EQ(views.size(), 13u);
  auto c = calibrate_camera(views, 640, 480);
  ASSERT_TRUE(c.ok()) << c.error().message;
  std::printf("left*.jpg: RMS %.3f px, fx %.1f fy %.1f cx %.1f cy %.1f k1 %.3f\n", c.value().rms_px,
              c.value().camera.fx, c.value().camera.fy, c.value().camera.cx, c.value().camera.cy, c.value().camera.k1);
  EXPECT_LT(c.value().rms_px, 0.25);          // 0.195 px measured
  EXPECT_NEAR(c.value().camera.cx, 320, 32);  // principal point within a tenth of the image of its centre
  EXPECT_NEAR(c.value().camera.cy, 240, 24);
  EXPECT_NEAR(c.value().camera.fx, c.value().camera.fy, 0.01 * c.value().camera.fx);
}

TEST(CameraCalibrationRealData, UclLaparoscopeReproducesTheReferenceIntrinsics) {
  const auto dir = kData / "calibration/ucl_laparoscope_chessboard_14x10";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << dir << " is absent";
  const auto model = read_xyz(dir / "chessboard_14_10_3.txt");
  ASSERT_EQ(model.size(), 140u);
  std::vector<TargetView> views;
  for (const auto& e : std::filesystem::directory_iterator(dir / "left"))
    if (e.path().string().ends_with(".points.txt")) {
      views.push_back({e.path().filename().string(), read_uv(e.path()), model});
      ASSERT_EQ(views.back().image_px.size(), 140u);
    }
  ASSERT_EQ(views.size(), 9u);
  auto c = calibrate_camera(views, 1920, 1080);
  ASSERT_TRUE(c.ok()) << c.error().message;
  const auto& r = c.value();
  // SOURCES.md: RMS 0.58 px, fx 2007, fy 2014, cx 945, cy 619; the upstream (scikit-surgeryvtk)
  // intrinsics are 2012.19, 2017.97, 944.72, 617.11 from its own calibration of these views.
  EXPECT_NEAR(r.rms_px, 0.58, 0.02);
  const std::pair<const char*, double> reference[] = {
      {"fx", 2012.186}, {"fy", 2017.966}, {"cx", 944.717}, {"cy", 617.109}};
  for (const auto& [name, value] : reference) {
    const auto& p = r.parameter(name);
    std::printf("%s %.2f +- %.2f (reference %.2f)\n", name, p.value, p.sd, value);
    EXPECT_LT(std::abs(p.value - value), 3 * p.sd) << name;
  }
}

TEST(CameraCalibrationRealData, UclDetectionsMatchTheReferenceCorners) {
  const auto dir = kData / "calibration/ucl_laparoscope_chessboard_14x10/left";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << dir << " is absent";
  const cv::Mat grey = cv::imread((dir / "left-1095.png").string(), cv::IMREAD_GRAYSCALE);
  ASSERT_EQ(grey.cols, 1920);
  auto d = detect_pattern(grey, Pattern{.cols = 14, .rows = 10, .spacing_mm = 3}, {.subpixel_window = 11});
  ASSERT_TRUE(d.ok()) << d.error().message;
  const auto reference = read_uv(dir / "left-1095.png.points.txt");
  double sum2 = 0;
  for (const auto& ref : reference) {
    double best = INFINITY;
    for (const auto& p : d.value().image_px) best = std::min(best, (p - ref).squaredNorm());
    sum2 += best;
  }
  std::printf("left-1095: edges %.2f px wide (squares %.1f px), %.3f px RMS from the reference corners\n",
              *d.value().edge_width_px, *d.value().square_px, std::sqrt(sum2 / 140));
  EXPECT_LT(std::sqrt(sum2 / 140), 0.1);
}

}  // namespace
}  // namespace lapnav::core::calib
