#include "lapnav/render/empty_space.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lapnav::render {

BlockVoxels block_voxels_along(const core::VolumeGeometry& g, double block_mm) {
  BlockVoxels b{};
  for (std::size_t a = 0; a < 3; ++a)
    b[a] = static_cast<std::size_t>(
        std::lround(std::clamp(block_mm / g.spacing_mm[static_cast<int>(a)], 1.0, static_cast<double>(g.size[a]))));
  return b;
}

BlockCounts block_counts(const core::VolumeGeometry& g, const BlockVoxels& b) {
  return {(g.size[0] + b[0] - 1) / b[0], (g.size[1] + b[1] - 1) / b[1], (g.size[2] + b[2] - 1) / b[2]};
}

namespace {

// The least and greatest value over each block's voxels and their one-voxel apron, found one axis
// at a time: along `axis`, block b's range is voxels bB - 1 .. (b + 1)B within the grid (B
// `per_block`); the other axes keep their cells.
struct Range {
  std::vector<float> lo, hi;
  std::array<std::size_t, 3> size;
};
Range reduce_axis(const float* lo, const float* hi, const std::array<std::size_t, 3>& size, std::size_t axis,
                  std::size_t per_block) {
  Range out;
  out.size = size;
  out.size[axis] = (size[axis] + per_block - 1) / per_block;
  out.lo.resize(out.size[0] * out.size[1] * out.size[2]);
  out.hi.resize(out.lo.size());
  const std::array<std::size_t, 3> stride{1, size[0], size[0] * size[1]};
  std::array<std::size_t, 3> c{};
  std::size_t to = 0;
  for (c[2] = 0; c[2] < out.size[2]; ++c[2])
    for (c[1] = 0; c[1] < out.size[1]; ++c[1])
      for (c[0] = 0; c[0] < out.size[0]; ++c[0], ++to) {
        const std::size_t b = c[axis];
        const std::size_t first = b * per_block > 0 ? b * per_block - 1 : 0,
                          last = std::min(size[axis] - 1, (b + 1) * per_block);
        std::size_t from = first * stride[axis];
        for (std::size_t a = 0; a < 3; ++a)
          if (a != axis) from += c[a] * stride[a];
        float least = lo[from], most = hi[from];
        for (std::size_t v = first + 1; v <= last; ++v) {
          from += stride[axis];
          least = std::min(least, lo[from]);
          most = std::max(most, hi[from]);
        }
        out.lo[to] = least, out.hi[to] = most;
      }
  return out;
}

}  // namespace

std::vector<std::uint8_t> block_occupancy(const std::vector<float>& values, const core::VolumeGeometry& g,
                                          const TransferFunction& tf, const BlockVoxels& b) {
  // Slice by slice along i and j (the slices' buffers reused: a fresh one the volume's size
  // costs more in page faults than the work), then along k.
  const std::array<std::size_t, 3> slice{g.size[0], g.size[1], 1};
  const BlockCounts blocks = block_counts(g, b);
  Range r{{}, {}, {blocks[0], blocks[1], g.size[2]}};
  const std::size_t per_slice = blocks[0] * blocks[1];
  r.lo.resize(per_slice * g.size[2]);
  r.hi.resize(r.lo.size());
  for (std::size_t k = 0; k < g.size[2]; ++k) {
    const float* voxels = values.data() + k * g.size[0] * g.size[1];
    const Range rows = reduce_axis(voxels, voxels, slice, 0, b[0]);
    const Range square = reduce_axis(rows.lo.data(), rows.hi.data(), rows.size, 1, b[1]);
    std::copy(square.lo.begin(), square.lo.end(), r.lo.begin() + static_cast<std::ptrdiff_t>(k * per_slice));
    std::copy(square.hi.begin(), square.hi.end(), r.hi.begin() + static_cast<std::ptrdiff_t>(k * per_slice));
  }
  r = reduce_axis(r.lo.data(), r.hi.data(), r.size, 2, b[2]);
  const std::size_t entries = tf.colour_sigma.size();
  // The transfer texture interpolates linearly: a value touches the entries either side of it.
  const auto entry = [&](float v) {
    return std::clamp((v - tf.low) / (tf.high - tf.low), 0.0, 1.0) * static_cast<double>(entries - 1);
  };
  std::vector<std::uint8_t> occupied(r.lo.size(), 0);
  for (std::size_t c = 0; c < occupied.size(); ++c) {
    const auto from = static_cast<std::size_t>(std::floor(entry(r.lo[c]))),
               to = static_cast<std::size_t>(std::ceil(entry(r.hi[c])));
    bool any = false;
    for (std::size_t e = from; e <= std::min(to, entries - 1) && !any; ++e) any = tf.colour_sigma[e][3] > 0;
    occupied[c] = any;
  }
  return occupied;
}

// One raster sweep per octant, from the far corner back: a clear block's distance is one more
// than the least of its 7 neighbours onwards along the octant (the outside: cap), as the nearest
// occupied block onwards is, one step nearer, the nearest onwards from one of them.
OctantDistances octant_distances(const std::vector<std::uint8_t>& occupied, const BlockCounts& size, std::uint8_t cap) {
  OctantDistances d;
  d.size = size;
  d.texels.assign(8 * occupied.size(), 0);
  const auto n = [&](std::size_t a) { return static_cast<std::ptrdiff_t>(size[a]); };
  for (unsigned octant = 0; octant < 8; ++octant) {
    const std::array<std::ptrdiff_t, 3> s{octant & 1 ? 1 : -1, octant & 2 ? 1 : -1, octant & 4 ? 1 : -1};
    // Cell c, walked from its last onwards along s (so its neighbours onwards come first).
    const auto from = [&](std::size_t a, std::ptrdiff_t c) { return s[a] > 0 ? n(a) - 1 - c : c; };
    const auto get = [&](std::ptrdiff_t i, std::ptrdiff_t j, std::ptrdiff_t k) -> std::uint8_t& {
      return d.texels[4 * static_cast<std::size_t>(2 * i + (octant & 1) + 2 * n(0) * (j + n(1) * k)) + (octant >> 1)];
    };
    for (std::ptrdiff_t ck = 0; ck < n(2); ++ck)
      for (std::ptrdiff_t cj = 0; cj < n(1); ++cj)
        for (std::ptrdiff_t ci = 0; ci < n(0); ++ci) {
          const std::ptrdiff_t i = from(0, ci), j = from(1, cj), k = from(2, ck);
          if (occupied[static_cast<std::size_t>(i + n(0) * (j + n(1) * k))]) continue;  // 0
          int least = cap;
          for (unsigned m = 1; m < 8; ++m) {
            const std::ptrdiff_t a = i + (m & 1 ? s[0] : 0), b = j + (m & 2 ? s[1] : 0), c = k + (m & 4 ? s[2] : 0);
            if (a < 0 || b < 0 || c < 0 || a >= n(0) || b >= n(1) || c >= n(2)) continue;  // outside: clear
            least = std::min<int>(least, get(a, b, c));
          }
          get(i, j, k) = static_cast<std::uint8_t>(std::min<int>(cap, least + 1));
        }
  }
  return d;
}

}  // namespace lapnav::render
