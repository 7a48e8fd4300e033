#pragma once
// Label maps: the planning result as an integer volume, 0 the background, each other
// value one structure (parenchyma, a vessel system, a tumour, a Couinaud territory), described
// by a label table.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "lapnav/core/result.hpp"
#include "lapnav/core/volume/volume.hpp"

namespace lapnav::core {

struct Label {
  std::uint16_t value = 0;
  std::string name;
  std::array<std::uint8_t, 3> colour{};  // sRGB
  double opacity = 1;                    // 0 transparent .. 1 opaque
};

struct LabelTable {
  std::vector<Label> labels;
  const Label* find(std::uint16_t value) const;
};

struct LabelCount {
  std::uint16_t value = 0;
  std::size_t voxels = 0;
};

// A box of voxels, both ends included.
struct IndexBox {
  std::array<std::size_t, 3> first{}, last{};
};

// The smallest box holding every voxel whose value is one of `values`; none when no voxel is.
std::optional<IndexBox> label_bounds(const Volume& labels, std::span<const std::uint16_t> values);

// The smallest box of `to`'s voxels that overlaps the space `box` of `from`'s voxels fills
// (each voxel reaching half a spacing around its centre), clipped to `to`; none when it lies
// outside `to`. A label map's box in its CT's voxels, whatever the grids of the two.
std::optional<IndexBox> box_in(const VolumeGeometry& from, const IndexBox& box, const VolumeGeometry& to);

// The non-zero values present, ascending, with their voxel counts. Label maps are 8- or 16-bit
// unsigned volumes (signed ones too, when no voxel is negative); anything else is refused.
Result<std::vector<LabelCount>> count_labels(const Volume& labels);

}  // namespace lapnav::core
