#pragma once
// The video layer (thesis sec. 4.3.2): the laparoscope's frame, uploaded in its
// capture format and converted to RGB on the GPU (BT.601 limited range for YUYV, UYVY and
// NV12, as the capture card sends them; RGB24 and BGR24 as they are), then drawn undistorted
// into the corrected image (its pinhole, core/camera/undistortion.hpp), either
//   grid  the thesis' way: N x N textured quads whose vertices carry the exact source point
//         (the forward model, eq. 4.4-4.5) and whose insides interpolate it; or
//   map   per pixel from a float texture of the exact map.
// Both sample the converted frame bilinearly; points of the corrected image the capture does
// not reach are black. A lens without distortion whose corrected image is its own is converted
// straight into the target as it is drawn (one pass, not two).
#include <cstdint>

#include "lapnav/camera/frame.hpp"
#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/render/gl_objects.hpp"

namespace lapnav::render {

enum class Undistortion { grid, map };

struct VideoLayerOptions {
  Undistortion undistortion = Undistortion::grid;
  int grid_n = 32;  // quads along each side (the thesis' N)
};

class VideoLayer {
 public:
  // `fourcc` is the capture format (V4L2); MJPEG is decoded on the CPU before, so refused here.
  static core::Result<VideoLayer> create(const core::CameraModel& lens, const core::CameraModel& corrected,
                                         std::uint32_t fourcc, const VideoLayerOptions& options = {});

  // Uploads and converts a frame of the layer's format and size.
  core::Status upload(const camera::Frame& frame);
  // Draws the corrected image into the bound target (its viewport the corrected image's size).
  void draw() const;
  // Draws, instead of colours, the source pixel each corrected pixel samples (x, y in the
  // red and green channels of a float target): what the undistortion does, to be measured.
  void draw_source_coordinates() const;

 private:
  VideoLayer() = default;
  void draw_with(const GlObject& program) const;
  void convert_with(const GlObject& program) const;  // the planes through a conversion program

  std::uint32_t fourcc_ = 0, width_ = 0, height_ = 0;
  Undistortion undistortion_ = Undistortion::grid;
  bool as_captured_ = false;  // the corrected image is the captured one
  GLsizei grid_vertices_ = 0;
  GlObject plane0_, plane1_, rgb_, rgb_framebuffer_, map_, grid_, convert_, convert_into_target_, undistort_,
      coordinates_;
};

}  // namespace lapnav::render
