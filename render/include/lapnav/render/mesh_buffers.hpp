#pragma once
// A triangle mesh (core/volume/label_surface.hpp) in GL buffers, for shader_parts.hpp's
// mesh_vertex: positions and normals interleaved as attributes 0 and 1, 32-bit indices. Shared
// by the label layer and the simulator's scene camera.
#include "lapnav/core/volume/label_surface.hpp"
#include "lapnav/render/gl_objects.hpp"

namespace lapnav::render {

struct MeshBuffers {
  GlObject vertices, indices;
  GLsizei index_count = 0;
};

MeshBuffers upload_mesh(const core::TriangleMesh& mesh);
// Draws its triangles with the program in use.
void draw_mesh(const MeshBuffers& mesh);

}  // namespace lapnav::render
