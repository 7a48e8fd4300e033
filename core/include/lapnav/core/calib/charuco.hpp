#pragma once
// ChArUco boards, where OpenCV's contrib aruco module is available: a chessboard
// whose white squares hold ArUco markers, so every corner is identified on its own and a view
// that shows only part of the board still calibrates. That matters at a laparoscope's close
// range, where the whole board rarely fits in the image, and at its edges, where the
// distortion is strongest.
#include <opencv2/core/mat.hpp>

#include <vector>

#include "lapnav/core/calib/pattern.hpp"

namespace lapnav::core::calib {

struct Detection;

// Whether this build has the aruco module (LAPNAV_HAVE_ARUCO).
bool charuco_available();

// Markers (cv::aruco::detectMarkers), then the chessboard corners between them
// (interpolateCornersCharuco: local homographies, then cornerSubPix). Refused with a reason
// when no marker of the board's dictionary is seen, or fewer than 6 corners are found, or the
// corners found all lie on one row or column (they do not determine a pose).
Result<Detection> detect_charuco(const cv::Mat& grey, const Pattern& pattern);

// The board as OpenCV prints it (CharucoBoard::draw): square (i, j) from the top-left is
// black where i + j is even; the k-th white square in row-major order holds marker k, centred,
// its bits (one border cell included) from the dictionary.
struct CharucoArtwork {
  Pattern pattern;
  std::vector<cv::Mat> markers;  // per marker: (bits + 2)^2 cells, 0 black, 255 white
};
Result<CharucoArtwork> charuco_artwork(const Pattern& pattern);
// Whether board point (x, y) mm is black; points off the squares are not.
bool charuco_black(const CharucoArtwork& board, double x_mm, double y_mm);

}  // namespace lapnav::core::calib
