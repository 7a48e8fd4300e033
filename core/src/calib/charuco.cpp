#include "lapnav/core/calib/charuco.hpp"

#include <cmath>

#include "lapnav/core/calib/target_detection.hpp"
#ifdef LAPNAV_HAVE_ARUCO
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <numbers>
#endif

namespace lapnav::core::calib {

#ifdef LAPNAV_HAVE_ARUCO

bool charuco_available() { return true; }

namespace {
cv::Ptr<cv::aruco::Dictionary> dictionary_of(const Pattern& p) {
  return cv::aruco::getPredefinedDictionary(static_cast<cv::aruco::PREDEFINED_DICTIONARY_NAME>(p.dictionary));
}
}  // namespace

Result<Detection> detect_charuco(const cv::Mat& grey, const Pattern& p) {
  const auto dictionary = dictionary_of(p);
  const auto board = cv::aruco::CharucoBoard::create(p.cols, p.rows, static_cast<float>(p.spacing_mm),
                                                     static_cast<float>(p.marker_mm), dictionary);
  std::vector<std::vector<cv::Point2f>> marker_corners;
  std::vector<int> marker_ids;
  cv::aruco::detectMarkers(grey, dictionary, marker_corners, marker_ids);
  if (marker_ids.empty())
    return Error{ErrorKind::not_found, "no ArUco marker of the " + describe(p) + " board in view"};
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, grey, board, corners, ids);
  if (ids.size() < 6)
    return Error{ErrorKind::not_found, std::to_string(ids.size()) + " ChArUco corners in view (" +
                                           std::to_string(marker_ids.size()) + " markers); 6 or more are needed"};
  // Corner id = row * (cols - 1) + column.
  bool one_row = true, one_column = true;
  for (const int id : ids) {
    one_row = one_row && id / (p.cols - 1) == ids.front() / (p.cols - 1);
    one_column = one_column && id % (p.cols - 1) == ids.front() % (p.cols - 1);
  }
  if (one_row || one_column)
    return Error{ErrorKind::not_found, "the ChArUco corners in view lie on one line of the board; they give no pose"};
  // Refined again with a window that stays on the chessboard corner's own four squares: OpenCV
  // 4.6 refines with an 11-px window wherever the markers are, and where the white rim between
  // a corner and the nearest marker is narrower (oblique views, the compressed edge of the
  // image) the marker's edges pull the corner by half a pixel. The rim is the distance to the
  // nearest marker corner over sqrt(2); a pixel more is left for the edges' blur.
  Detection d;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    double nearest = INFINITY;
    for (const auto& marker : marker_corners)
      for (const auto& c : marker) nearest = std::min(nearest, static_cast<double>(cv::norm(c - corners[i])));
    const int w = std::clamp(static_cast<int>(nearest / std::numbers::sqrt2 - 1.0), 2, 10);
    std::vector<cv::Point2f> corner{corners[i]};
    cv::cornerSubPix(grey, corner, {w, w}, {-1, -1}, {cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4});
    d.image_px.emplace_back(corner[0].x, corner[0].y);
    d.ids.push_back(ids[i]);
  }
  return d;
}

Result<CharucoArtwork> charuco_artwork(const Pattern& p) {
  if (p.kind != PatternKind::charuco) return invalid(describe(p) + " is not a ChArUco board");
  CharucoArtwork a{p, {}};
  const auto dictionary = dictionary_of(p);
  const int markers = (p.cols * p.rows) / 2;
  for (int k = 0; k < markers; ++k) {
    cv::Mat bits;
    dictionary->drawMarker(k, dictionary->markerSize + 2, bits, 1);
    a.markers.push_back(bits);
  }
  return a;
}

#else

bool charuco_available() { return false; }

namespace {
Error no_aruco(const Pattern& p) {
  return Error{ErrorKind::unsupported, describe(p) +
                                           ": this build has no ChArUco support (OpenCV's contrib aruco module, "
                                           "libopencv-contrib-dev, was not found)"};
}
}  // namespace

Result<Detection> detect_charuco(const cv::Mat&, const Pattern& p) { return no_aruco(p); }
Result<CharucoArtwork> charuco_artwork(const Pattern& p) { return no_aruco(p); }

#endif

bool charuco_black(const CharucoArtwork& a, double x, double y) {
  const Pattern& p = a.pattern;
  const double s = p.spacing_mm;
  const double i = std::floor(x / s), j = std::floor(y / s);
  if (i < 0 || j < 0 || i >= p.cols || j >= p.rows) return false;
  const auto col = static_cast<int>(i), row = static_cast<int>(j);
  if ((col + row) % 2 == 0) return true;
  // The white squares before this one, row-major: half of each full row (rounded by parity), then this row's.
  const int k = (row * p.cols + col) / 2;
  if (k >= static_cast<int>(a.markers.size())) return false;
  const cv::Mat& bits = a.markers[static_cast<std::size_t>(k)];
  const double inset = 0.5 * (s - p.marker_mm), cell = p.marker_mm / bits.cols;
  const double u = (x - col * s - inset) / cell, v = (y - row * s - inset) / cell;
  if (u < 0 || v < 0 || u >= bits.cols || v >= bits.rows) return false;
  return bits.at<std::uint8_t>(static_cast<int>(v), static_cast<int>(u)) == 0;
}

}  // namespace lapnav::core::calib
