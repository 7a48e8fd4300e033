#include "lapnav/render/mesh_buffers.hpp"

#include <cstdint>
#include <vector>

namespace lapnav::render {

MeshBuffers upload_mesh(const core::TriangleMesh& mesh) {
  std::vector<float> interleaved;
  interleaved.reserve(6 * mesh.positions_mm.size());
  for (std::size_t v = 0; v < mesh.positions_mm.size(); ++v) {
    interleaved.insert(interleaved.end(), mesh.positions_mm[v].data(), mesh.positions_mm[v].data() + 3);
    interleaved.insert(interleaved.end(), mesh.normals[v].data(), mesh.normals[v].data() + 3);
  }
  MeshBuffers b;
  b.vertices = make_buffer();
  glBindBuffer(GL_ARRAY_BUFFER, b.vertices.name());
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(interleaved.size() * sizeof(float)), interleaved.data(),
               GL_STATIC_DRAW);
  b.indices = make_buffer();
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, b.indices.name());
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(mesh.indices.size() * sizeof(std::uint32_t)),
               mesh.indices.data(), GL_STATIC_DRAW);
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, 0);
  b.index_count = static_cast<GLsizei>(mesh.indices.size());
  return b;
}

void draw_mesh(const MeshBuffers& mesh) {
  glBindBuffer(GL_ARRAY_BUFFER, mesh.vertices.name());
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, mesh.indices.name());
  glEnableVertexAttribArray(0);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), reinterpret_cast<const void*>(3 * sizeof(float)));
  glDrawElements(GL_TRIANGLES, mesh.index_count, GL_UNSIGNED_INT, nullptr);
  glDisableVertexAttribArray(0);
  glDisableVertexAttribArray(1);
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, 0);
}

}  // namespace lapnav::render
