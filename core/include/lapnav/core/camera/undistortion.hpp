#pragma once
// Undistorting the video (thesis sec. 4.3.2): for each pixel of the corrected image,
// where to read the captured one. That direction needs only the forward model (4.4), so the
// map is exact; the renderer either reads it per pixel from a texture or, as the thesis does,
// interpolates it over a grid of N x N textured quads, whose error grid_error() measures.
#include <vector>

#include "lapnav/core/camera/camera_model.hpp"

namespace lapnav::core {

// For the corrected image (`corrected`: its size and pinhole, no distortion) the pixel of the
// captured image (`lens`) each of its pixels shows: row-major, x then y, in float as GPU maps
// are.
struct UndistortionMap {
  std::uint32_t width = 0, height = 0;
  std::vector<float> source_x, source_y;
};

UndistortionMap make_undistortion_map(const CameraModel& lens, const CameraModel& corrected);

// The captured pixel that the corrected image's point `corrected_pixel` shows (the map at any
// point: pixel centres at whole numbers).
Eigen::Vector2d undistortion_source(const CameraModel& lens, const CameraModel& corrected,
                                    const Eigen::Vector2d& corrected_pixel);

// The corrected image's pinhole for a lens: the same focal lengths and principal point, no
// distortion (the thesis' choice; parts of the corrected image fall outside the capture).
CameraModel pinhole_of(const CameraModel& lens);

// The error of the grid-of-quads approximation with n x n quads over the corrected image: the
// map sampled exactly at the (n+1)^2 vertices and bilinearly in between, against the exact
// map at every pixel.
struct GridError {
  double max_px = 0, rms_px = 0;
};

GridError grid_error(const CameraModel& lens, const CameraModel& corrected, int n);

// How far from the principal point (in normalised image coordinates, distorted) the model can
// be inverted: the distorted radius where the radial part r (1 + k1 r^2 + ...) stops growing.
// Inside it the inverse (CameraModel::undistort) is unique; beyond it a lens model fitted to
// data is extrapolating and folds back. A fisheye inverts at most out to the radius where its
// rays are 90 deg off the axis. Searched out to the distorted radius `limit`, which is
// returned when the model does not fold before it.
double invertible_radius(const CameraModel& lens, double limit);

// 1.5 times the distorted radius of the image's farthest corner: far enough to say that a
// model inverts across the whole image.
double beyond_the_image(const CameraModel& lens);

}  // namespace lapnav::core
