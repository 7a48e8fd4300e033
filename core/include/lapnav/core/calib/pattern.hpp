#pragma once
// Calibration patterns: the planar targets a camera is calibrated from, and where
// their features lie on the target, in OpenCV's order, so detections pair with them by index.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "lapnav/core/result.hpp"

namespace lapnav::core::calib {

enum class PatternKind { chessboard, asymmetric_circles, charuco };

struct Pattern {
  PatternKind kind = PatternKind::chessboard;
  // OpenCV's patternSize: inner corners (chessboard), or circles per row x rows (circle grid);
  // ChArUco: squares across x squares down.
  int cols = 9, rows = 6;
  // Chessboard and ChArUco: the square's side. Circle grid: the distance between rows, as
  // OpenCV's calibration sample lays it out: circle (i, j) at ((2i + j mod 2) s, j s, 0).
  double spacing_mm = 20;
  // ChArUco only: the ArUco markers' side, inside the white squares, and their dictionary
  // (OpenCV's cv::aruco::PREDEFINED_DICTIONARY_NAME, DICT_4X4_50 = 0 ... DICT_7X7_1000 = 15).
  double marker_mm = 0;
  int dictionary = 5;  // DICT_5X5_100
};

// "chessboard:9x6:25" (inner corners, square mm), "circles:4x11:20" (circles per row x
// rows, row spacing mm) or "charuco:7x5:30:22[:5X5_100]" (squares across x down, square mm,
// marker mm, dictionary); anything else is refused with what was expected.
Result<Pattern> parse_pattern(const std::string& text);
std::string describe(const Pattern& pattern);

// The features in the target frame (z = 0), row-major, i fastest: OpenCV's order. A ChArUco
// board's are its inner chessboard corners, (i + 1, j + 1) squares from its top-left corner,
// numbered as OpenCV's charuco ids.
std::vector<Eigen::Vector3d> pattern_points_mm(const Pattern& pattern);

}  // namespace lapnav::core::calib
