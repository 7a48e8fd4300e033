#pragma once
// A chessboard calibration target seen by a known camera (issue 4): every pixel is rendered
// by casting its ray through the exact inverse of the lens model (core::CameraModel,
// thesis eq. 4.1-4.5) onto the board plane, supersampled S x S, and 4S x 4S where those
// samples disagree (an edge crosses the pixel), for the area coverage of the squares'
// edges. So the inner corners' true pixels are known exactly: corners_px().
#include <vector>

#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/sim/sim_capture_card.hpp"

namespace lapnav::sim {

struct ChessboardTarget {
  int inner_cols = 9, inner_rows = 6;  // inner corners; OpenCV's patternSize
  double square_mm = 20;
  // Inner corner (i, j) lies at (i, j, 0) * square_mm in the board frame.
  core::Pose T_camera_board;
  int supersample = 4;  // S
};

// The pixel of inner corner (i, j), row-major (i fastest).
std::vector<Eigen::Vector2d> chessboard_corners_px(const ChessboardTarget& board, const core::CameraModel& camera);

// Renders the board (black and white squares, a white margin one square wide, grey around)
// into an RGB24 image of camera.width x camera.height.
void render_chessboard(const ChessboardTarget& board, const core::CameraModel& camera, std::vector<std::uint8_t>& rgb);

// The card's painter: the rendering, computed once, encoded into each frame's format.
FramePainter chessboard_painter(ChessboardTarget board, core::CameraModel camera);

// A PAL laparoscope-like camera and a board pose in front of it, for `sim:chessboard`.
core::CameraModel default_sim_camera(std::uint32_t width, std::uint32_t height);
ChessboardTarget default_sim_chessboard();

}  // namespace lapnav::sim
