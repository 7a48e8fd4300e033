#include "lapnav/core/volume/volume.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "lapnav/core/check.hpp"
#include "lapnav/core/sentence.hpp"

namespace lapnav::core {

std::string_view voxel_type_name(VoxelType type) {
  switch (type) {
    case VoxelType::uint8: return "uint8";
    case VoxelType::int8: return "int8";
    case VoxelType::uint16: return "uint16";
    case VoxelType::int16: return "int16";
    case VoxelType::uint32: return "uint32";
    case VoxelType::int32: return "int32";
    case VoxelType::float32: return "float32";
  }
  return "?";
}

std::size_t voxel_bytes(VoxelType type) {
  switch (type) {
    case VoxelType::uint8:
    case VoxelType::int8: return 1;
    case VoxelType::uint16:
    case VoxelType::int16: return 2;
    case VoxelType::uint32:
    case VoxelType::int32:
    case VoxelType::float32: return 4;
  }
  return 0;
}

bool is_integer(VoxelType type) { return type != VoxelType::float32; }

Eigen::Matrix4d VolumeGeometry::index_to_physical() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = direction * spacing_mm.asDiagonal();
  m.topRightCorner<3, 1>() = origin_mm;
  return m;
}

Eigen::Vector3d VolumeGeometry::physical(const Eigen::Vector3d& index) const {
  return origin_mm + direction * spacing_mm.cwiseProduct(index);
}

Eigen::Vector3d VolumeGeometry::index(const Eigen::Vector3d& physical_mm) const {
  // The direction is orthonormal (invalid() refuses anything else), so its inverse is its transpose.
  return (direction.transpose() * (physical_mm - origin_mm)).cwiseQuotient(spacing_mm);
}

bool VolumeGeometry::contains(const Eigen::Vector3d& physical_mm) const {
  const Eigen::Vector3d ijk = index(physical_mm);
  for (int a = 0; a < 3; ++a)
    if (!(ijk[a] >= -0.5 && ijk[a] <= static_cast<double>(size[a]) - 0.5)) return false;
  return true;
}

std::optional<std::string> VolumeGeometry::invalid() const {
  for (const std::size_t n : size)
    if (n > max_voxels)
      return sentence("an axis of %.0f voxels is more than lapnav reads (%.0f voxels in all)", static_cast<double>(n),
                      static_cast<double>(max_voxels));
  if (voxel_count() == 0) return "the volume has no voxels";
  if (static_cast<double>(size[0]) * static_cast<double>(size[1]) * static_cast<double>(size[2]) >
      static_cast<double>(max_voxels))
    return sentence("%.0f voxels are more than lapnav reads (%.0f)",
                    static_cast<double>(size[0]) * static_cast<double>(size[1]) * static_cast<double>(size[2]),
                    static_cast<double>(max_voxels));
  for (int a = 0; a < 3; ++a)
    if (!(std::isfinite(spacing_mm[a]) && spacing_mm[a] > 0))
      return sentence("the spacing along index axis %.0f is %g mm; it must be positive", a, spacing_mm[a]);
  if (!origin_mm.allFinite()) return "the origin is not finite";
  if (!direction.allFinite()) return "the direction cosines are not finite";
  const double deviation = (direction.transpose() * direction - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (deviation > 1e-4)
    return sentence("the direction cosines are not orthonormal (off by %.2g): sheared volumes are not supported",
                    deviation);
  return std::nullopt;
}

Volume Volume::zeros(const VolumeGeometry& geometry, VoxelType type) {
  Volume v;
  v.geometry = geometry;
  v.type = type;
  v.data.assign(geometry.voxel_count() * voxel_bytes(type), std::byte{0});
  return v;
}

const std::byte* Volume::checked(VoxelType asked) const {
  LAPNAV_CHECK(
      asked == type && data.size() == geometry.voxel_count() * voxel_bytes(type),
      std::string("a ").append(voxel_type_name(type)).append(" volume read as ").append(voxel_type_name(asked)));
  return data.data();
}

namespace {
template <class T>
double load(const std::byte* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return static_cast<double>(v);
}
}  // namespace

double Volume::value(std::size_t linear) const {
  const std::byte* p = data.data() + linear * voxel_bytes(type);
  switch (type) {
    case VoxelType::uint8: return load<std::uint8_t>(p);
    case VoxelType::int8: return load<std::int8_t>(p);
    case VoxelType::uint16: return load<std::uint16_t>(p);
    case VoxelType::int16: return load<std::int16_t>(p);
    case VoxelType::uint32: return load<std::uint32_t>(p);
    case VoxelType::int32: return load<std::int32_t>(p);
    case VoxelType::float32: return load<float>(p);
  }
  return std::numeric_limits<double>::quiet_NaN();
}

std::pair<double, double> Volume::range() const {
  const std::size_t n = data.size() / voxel_bytes(type);
  if (n == 0) return {0, 0};
  double lo = value(0), hi = lo;
  for (std::size_t i = 1; i < n; ++i) {
    const double v = value(i);
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  return {lo, hi};
}

}  // namespace lapnav::core
