#include "lapnav/core/calib/pattern.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <optional>

namespace lapnav::core::calib {
namespace {

// OpenCV's predefined ArUco dictionaries, in the order of their enum: 4X4_50 = 0 ... 7X7_1000 = 15.
std::optional<int> dictionary_index(const std::string& name) {
  static const char* const kSizes[] = {"50", "100", "250", "1000"};
  for (int bits = 4; bits <= 7; ++bits)
    for (int k = 0; k < 4; ++k)
      if (name == std::to_string(bits) + "X" + std::to_string(bits) + "_" + kSizes[k]) return (bits - 4) * 4 + k;
  return std::nullopt;
}

std::string dictionary_name(int index) {
  static const char* const kSizes[] = {"50", "100", "250", "1000"};
  const int bits = 4 + index / 4;
  return std::to_string(bits) + "X" + std::to_string(bits) + "_" + kSizes[index % 4];
}

Result<Pattern> parse_charuco(const std::string& text, const std::string& rest) {
  Pattern p;
  p.kind = PatternKind::charuco;
  char dict[32] = {};
  const int n = std::sscanf(rest.c_str(), "%dx%d:%lf:%lf:%31s", &p.cols, &p.rows, &p.spacing_mm, &p.marker_mm, dict);
  if (n != 4 && n != 5)
    return invalid("--pattern " + text +
                   ": expected charuco:COLSxROWS:SQUARE_MM:MARKER_MM[:DICT] "
                   "such as charuco:7x5:30:22:5X5_100");
  if (n == 5) {
    const auto index = dictionary_index(dict);
    if (!index)
      return invalid("--pattern " + text +
                     ": the dictionary must be one of OpenCV's NXN_M, N 4 to 7, "
                     "M 50, 100, 250 or 1000 (e.g. 5X5_100)");
    p.dictionary = *index;
  }
  if (p.cols < 3 || p.rows < 3 || p.cols > 100 || p.rows > 100)
    return invalid("--pattern " + text + ": between 3 and 100 squares per row and column");
  if (!(p.spacing_mm > 0) || !std::isfinite(p.spacing_mm) || !(p.marker_mm > 0) || !(p.marker_mm < p.spacing_mm))
    return invalid("--pattern " + text + ": the marker must be smaller than the square, both positive mm");
  const int markers = (p.cols * p.rows) / 2,
            dictionary_size = std::array{50, 100, 250, 1000}[static_cast<std::size_t>(p.dictionary % 4)];
  if (markers > dictionary_size)
    return invalid("--pattern " + text + ": " + std::to_string(markers) + " markers, more than the " +
                   std::to_string(dictionary_size) + " of dictionary " + dictionary_name(p.dictionary));
  return p;
}

}  // namespace

Result<Pattern> parse_pattern(const std::string& text) {
  const auto refuse = [&] {
    return invalid(
        "--pattern: expected chessboard:COLSxROWS:SQUARE_MM, "
        "circles:COLSxROWS:SPACING_MM or charuco:COLSxROWS:SQUARE_MM:MARKER_MM[:DICT] "
        "(e.g. chessboard:9x6:25), got '" +
        text + "'");
  };
  Pattern p;
  const auto colon = text.find(':');
  if (colon == std::string::npos) return refuse();
  const std::string kind = text.substr(0, colon);
  if (kind == "chessboard")
    p.kind = PatternKind::chessboard;
  else if (kind == "circles")
    p.kind = PatternKind::asymmetric_circles;
  else if (kind == "charuco")
    return parse_charuco(text, text.substr(colon + 1));
  else
    return refuse();
  char extra = 0;
  if (std::sscanf(text.c_str() + colon + 1, "%dx%d:%lf%c", &p.cols, &p.rows, &p.spacing_mm, &extra) != 3)
    return refuse();
  if (p.cols < 2 || p.rows < 2 || p.cols > 100 || p.rows > 100)
    return invalid("--pattern " + text + ": between 2 and 100 features per row and column");
  if (p.kind == PatternKind::chessboard && p.cols == p.rows)
    return invalid("--pattern " + text +
                   ": a square chessboard has no defined orientation; use one with unequal sides");
  if (!(p.spacing_mm > 0) || !std::isfinite(p.spacing_mm))
    return invalid("--pattern " + text + ": the spacing must be a positive number of mm");
  return p;
}

std::string describe(const Pattern& p) {
  char s[96];
  if (p.kind == PatternKind::charuco) {
    std::snprintf(s, sizeof s, "charuco:%dx%d:%g:%g:%s", p.cols, p.rows, p.spacing_mm, p.marker_mm,
                  dictionary_name(p.dictionary).c_str());
    return s;
  }
  std::snprintf(s, sizeof s, "%s:%dx%d:%g", p.kind == PatternKind::chessboard ? "chessboard" : "circles", p.cols,
                p.rows, p.spacing_mm);
  return s;
}

std::vector<Eigen::Vector3d> pattern_points_mm(const Pattern& p) {
  std::vector<Eigen::Vector3d> out;
  if (p.kind == PatternKind::charuco) {
    for (int j = 1; j < p.rows; ++j)
      for (int i = 1; i < p.cols; ++i) out.emplace_back(i * p.spacing_mm, j * p.spacing_mm, 0.0);
    return out;
  }
  out.reserve(static_cast<std::size_t>(p.cols) * static_cast<std::size_t>(p.rows));
  for (int j = 0; j < p.rows; ++j)
    for (int i = 0; i < p.cols; ++i) {
      const double x = p.kind == PatternKind::chessboard ? i : 2 * i + (j % 2);
      out.emplace_back(x * p.spacing_mm, j * p.spacing_mm, 0.0);
    }
  return out;
}

}  // namespace lapnav::core::calib
