#pragma once
// Empty-space skipping's blocks for the ray caster (volume_layer.hpp; thesis sec. 6.2.5): which
// blocks of B^3 voxels the transfer function leaves clear, and how far each lies from one it
// does not, looking one way. A ray whose direction's signs are s, in a block at distance n for
// s, crosses the n x n x n blocks from its own onwards along s without meeting anything, so it
// leaps to where it leaves them: one leap across a wide gap where blocks one at a time took
// many (anisotropic Chebyshev distance maps: Deakin and Knackstedt, Computers & Graphics 94,
// 2020). Looking one way only, a ray that runs beside a vessel leaps as far as the vessel lies
// behind or beside it allows.
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "lapnav/core/volume/volume.hpp"
#include "lapnav/render/volume_layer.hpp"

namespace lapnav::render {

using BlockCounts = std::array<std::size_t, 3>;  // blocks along i, j, k, i fastest in their arrays

// The blocks of `block_voxels`^3 voxels covering g's grid (the last along an axis partial).
BlockCounts block_counts(const core::VolumeGeometry& g, std::size_t block_voxels);

// Per block: 1 where the transfer function's extinction is non-zero somewhere between the least
// and the greatest value of the block's voxels and their one-voxel apron (all that trilinear
// interpolation inside the block reads, and so every value it can give), 0 where every sample in
// the block is clear. `values` are g's voxels.
std::vector<std::uint8_t> block_occupancy(const std::vector<float>& values, const core::VolumeGeometry& g, const TransferFunction& tf,
                                          std::size_t block_voxels);

// The direction's octant: bit 0 set where it goes towards increasing i, bit 1 j, bit 2 k.
// Per block b and octant: the largest n, up to `cap`, for which the blocks b + m, 0 <= |m_a| < n
// with m_a's sign the octant's along each axis a, are all clear (the grid's outside counting as
// clear); 0 on an occupied block.
struct OctantDistances {
  BlockCounts size{};
  // The texture's: 2 nx x ny x nz RGBA texels, block (i, j, k)'s octant o in texel
  // (2 i + (o & 1), j, k), channel o >> 1.
  std::vector<std::uint8_t> texels;
  std::uint8_t at(std::size_t i, std::size_t j, std::size_t k, unsigned octant) const {
    return texels[4 * (2 * i + (octant & 1) + 2 * size[0] * (j + size[1] * k)) + (octant >> 1)];
  }
};
OctantDistances octant_distances(const std::vector<std::uint8_t>& occupied, const BlockCounts& size, std::uint8_t cap = 255);

}  // namespace lapnav::render
