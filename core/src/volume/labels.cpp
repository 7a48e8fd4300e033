#include "lapnav/core/volume/labels.hpp"

#include <algorithm>
#include <cmath>

#include "lapnav/core/sentence.hpp"

namespace lapnav::core {

const Label* LabelTable::find(std::uint16_t value) const {
  const auto it = std::find_if(labels.begin(), labels.end(), [&](const Label& l) { return l.value == value; });
  return it == labels.end() ? nullptr : &*it;
}

namespace {
template <class T>
Result<std::vector<LabelCount>> histogram(std::span<const T> voxels) {
  std::vector<std::size_t> counts(std::size_t{1} << (8 * sizeof(T)), 0);
  for (const T v : voxels) {
    if (v < 0) return invalid(sentence("a label map holds the negative value %.0f; labels are 1 to 65535", v));
    ++counts[static_cast<std::size_t>(v)];
  }
  std::vector<LabelCount> present;
  for (std::size_t value = 1; value < counts.size(); ++value)
    if (counts[value] > 0) present.push_back({static_cast<std::uint16_t>(value), counts[value]});
  return present;
}
}  // namespace

Result<std::vector<LabelCount>> count_labels(const Volume& labels) {
  switch (labels.type) {
    case VoxelType::uint8: return histogram(labels.voxels<std::uint8_t>());
    case VoxelType::int8: return histogram(labels.voxels<std::int8_t>());
    case VoxelType::uint16: return histogram(labels.voxels<std::uint16_t>());
    case VoxelType::int16: return histogram(labels.voxels<std::int16_t>());
    default:
      return invalid(
          std::string("a label map must hold 8- or 16-bit integers, not ").append(voxel_type_name(labels.type)));
  }
}

std::optional<IndexBox> label_bounds(const Volume& labels, std::span<const std::uint16_t> values) {
  const VolumeGeometry& g = labels.geometry;
  std::optional<IndexBox> box;
  for (std::size_t k = 0; k < g.size[2]; ++k)
    for (std::size_t j = 0; j < g.size[1]; ++j)
      for (std::size_t i = 0; i < g.size[0]; ++i) {
        const double v = labels.value(g.linear(i, j, k));
        if (std::find(values.begin(), values.end(), v) == values.end()) continue;
        if (!box) box = IndexBox{{i, j, k}, {i, j, k}};
        const std::array<std::size_t, 3> p{i, j, k};
        for (std::size_t a = 0; a < 3; ++a)
          box->first[a] = std::min(box->first[a], p[a]), box->last[a] = std::max(box->last[a], p[a]);
      }
  return box;
}

std::optional<IndexBox> box_in(const VolumeGeometry& from, const IndexBox& box, const VolumeGeometry& to) {
  Eigen::Vector3d low = Eigen::Vector3d::Constant(INFINITY), high = Eigen::Vector3d::Constant(-INFINITY);
  for (int corner = 0; corner < 8; ++corner) {
    Eigen::Vector3d index;
    for (int a = 0; a < 3; ++a) {
      const auto u = static_cast<std::size_t>(a);
      index[a] = (corner >> a & 1) ? static_cast<double>(box.last[u]) + 0.5 : static_cast<double>(box.first[u]) - 0.5;
    }
    const Eigen::Vector3d in_to = to.index(from.physical(index));
    low = low.cwiseMin(in_to), high = high.cwiseMax(in_to);
  }
  // Voxel c of `to` reaches from c - 0.5 to c + 0.5: it overlaps (low, high) when c > low - 0.5
  // and c < high + 0.5. The margin keeps a face both grids share from adding a voxel.
  constexpr double kMargin = 1e-6;
  IndexBox out;
  for (int a = 0; a < 3; ++a) {
    const auto u = static_cast<std::size_t>(a);
    const double first = std::max(std::floor(low[a] - 0.5 + kMargin) + 1, 0.0);
    const double last = std::min(std::ceil(high[a] + 0.5 - kMargin) - 1, static_cast<double>(to.size[u]) - 1);
    if (first > last) return std::nullopt;
    out.first[u] = static_cast<std::size_t>(first);
    out.last[u] = static_cast<std::size_t>(last);
  }
  return out;
}

}  // namespace lapnav::core
