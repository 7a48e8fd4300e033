#pragma once
// The label layer: the planning's structures (core/volume/label_surface.hpp) as
// semi-transparent surfaces over the video, each in its label's colour and opacity, shaded by
// Phong's headlight (shader_parts.hpp), both faces, as the volume layer shades.
//
// Transparency is order-independent, by weighted blended OIT (McGuire and Bavoil 2013, "Weighted
// Blended Order-Independent Transparency", JCGT 2(2)): every fragment adds its premultiplied
// colour times a depth weight to one sum, alpha times the weight to another, and multiplies a
// third, the revealage, by (1 - alpha); a full-screen pass then draws, premultiplied over the
// target,
//   colour = (sum c alpha w / sum alpha w) (1 - revealage),  alpha = 1 - revealage,
// with their depth weight w = alpha clamp(0.03 / (1e-5 + (z / 2000 mm)^4), 1e-2, 3e3), z the
// fragment's depth. The opacity is exact in any order; the colour is a mean in which nearer
// surfaces count more, which no draw order changes. The sums live in half-float targets the
// layer owns, of the size it is made for. One blend function serves both (GL ES 3.0 has no
// per-target blending): (ONE, ONE) on colour, (ZERO, ONE_MINUS_SRC_ALPHA) on alpha, so the
// first target's alpha is the revealage and the second's red the sum of alpha w.
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/core/volume/label_surface.hpp"
#include "lapnav/render/gl_objects.hpp"
#include "lapnav/render/mesh_buffers.hpp"

namespace lapnav::render {

struct LabelMesh {
  core::TriangleMesh mesh;          // CT mm
  Eigen::Vector3f colour{1, 1, 1};  // 0..1, as displayed
  float opacity = 1;                // 0..1
};

class LabelLayer {
 public:
  // For a target of width x height (the corrected image's size).
  static core::Result<LabelLayer> create(std::span<const LabelMesh> meshes, std::uint32_t width, std::uint32_t height);

  // Draws over the bound target (its viewport the camera's image) for the camera at T_camera_ct.
  // Where that target has a depth buffer of the layer's size, surfaces behind its depth are
  // hidden: the caller clears it (far) or lets the volume layer write it.
  void draw(const core::CameraModel& camera, const core::Pose& T_camera_ct) const;
  // The same, the meshes drawn in the given order (indices into the list made with; one beyond
  // it is a programming error): the result must not depend on it.
  void draw(const core::CameraModel& camera, const core::Pose& T_camera_ct, std::span<const std::size_t> order) const;

  std::size_t triangle_count() const;

 private:
  LabelLayer() = default;
  struct Surface {
    MeshBuffers mesh;
    Eigen::Vector3f colour;
    float opacity = 1;
  };
  std::vector<Surface> surfaces_;
  std::vector<std::size_t> listed_order_;  // 0, 1, ...: the order they were listed in, made once
  std::uint32_t width_ = 0, height_ = 0;
  GlObject accumulation_, weights_, depth_, framebuffer_, surface_program_, composite_program_;
};

}  // namespace lapnav::render
