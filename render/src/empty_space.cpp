#include "lapnav/render/empty_space.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lapnav::render {

BlockCounts block_counts(const core::VolumeGeometry& g, std::size_t b) {
  return {(g.size[0] + b - 1) / b, (g.size[1] + b - 1) / b, (g.size[2] + b - 1) / b};
}

std::vector<std::uint8_t> block_occupancy(const std::vector<float>& values, const core::VolumeGeometry& g, const TransferFunction& tf,
                                          std::size_t b) {
  const BlockCounts blocks = block_counts(g, b);
  const std::size_t entries = tf.colour_sigma.size();
  // The transfer texture interpolates linearly: a value touches the entries either side of it.
  const auto entry = [&](float v) { return std::clamp((v - tf.low) / (tf.high - tf.low), 0.0, 1.0) * static_cast<double>(entries - 1); };
  std::vector<std::uint8_t> occupied(blocks[0] * blocks[1] * blocks[2], 0);
  for (std::size_t bk = 0; bk < blocks[2]; ++bk)
    for (std::size_t bj = 0; bj < blocks[1]; ++bj)
      for (std::size_t bi = 0; bi < blocks[0]; ++bi) {
        const std::array<std::size_t, 3> block{bi, bj, bk};
        std::array<std::size_t, 3> first{}, last{};
        for (std::size_t a = 0; a < 3; ++a) {
          first[a] = block[a] * b > 0 ? block[a] * b - 1 : 0;
          last[a] = std::min(g.size[a] - 1, (block[a] + 1) * b);
        }
        float lo = std::numeric_limits<float>::max(), hi = std::numeric_limits<float>::lowest();
        for (std::size_t k = first[2]; k <= last[2]; ++k)
          for (std::size_t j = first[1]; j <= last[1]; ++j)
            for (std::size_t i = first[0]; i <= last[0]; ++i) {
              const float v = values[g.linear(i, j, k)];
              lo = std::min(lo, v);
              hi = std::max(hi, v);
            }
        const auto from = static_cast<std::size_t>(std::floor(entry(lo))), to = static_cast<std::size_t>(std::ceil(entry(hi)));
        bool any = false;
        for (std::size_t e = from; e <= std::min(to, entries - 1) && !any; ++e) any = tf.colour_sigma[e][3] > 0;
        occupied[bi + blocks[0] * (bj + blocks[1] * bk)] = any;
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
