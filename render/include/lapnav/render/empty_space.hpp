#pragma once
// Empty-space skipping's blocks for the ray caster (volume_layer.hpp; thesis sec. 6.2.5): which
// blocks of voxels the transfer function leaves clear, and how far each lies from one it
// does not, looking one way. A ray whose direction's signs are s, in a block at distance n for
// s, crosses the n x n x n blocks from its own onwards along s without meeting anything, so it
// leaps to where it leaves them: one leap across a wide gap where blocks one at a time would
// take many (anisotropic Chebyshev distance maps: Deakin and Knackstedt, Computers & Graphics 94,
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
using BlockVoxels = std::array<std::size_t, 3>;  // a block's voxels along i, j, k

// Blocks about `block_mm` long along each of g's axes: the whole number of voxels nearest it,
// one at least and the grid's at most. 1.5 mm makes blocks of 2 x 2 x 1 of a CT's 0.7 x 0.7 x
// 2.5 mm voxels, not cubes in voxels, 3.6 times as long along k as across: a leap of n blocks
// would need the way clear 3.6 times as far along k as it goes across, and leaps across would
// be shorter (bench_liver_scene's block table measures the sizes).
BlockVoxels block_voxels_along(const core::VolumeGeometry& g, double block_mm);

// The blocks of `block` voxels covering g's grid (the last along an axis partial).
BlockCounts block_counts(const core::VolumeGeometry& g, const BlockVoxels& block);

// Per block: 1 where the transfer function's extinction is non-zero somewhere between the least
// and the greatest value of the block's voxels and their one-voxel apron (all that trilinear
// interpolation inside the block reads, and so every value it can give), 0 where every sample in
// the block is clear. `values` are g's voxels.
std::vector<std::uint8_t> block_occupancy(const std::vector<float>& values, const core::VolumeGeometry& g,
                                          const TransferFunction& tf, const BlockVoxels& block);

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
OctantDistances octant_distances(const std::vector<std::uint8_t>& occupied, const BlockCounts& size,
                                 std::uint8_t cap = 255);

}  // namespace lapnav::render
