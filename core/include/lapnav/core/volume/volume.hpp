#pragma once
// A scalar volume with its physical geometry (docs/architecture.md "Frames, units, time": origin, spacing and direction
// cosines, LPS as in DICOM). The centre of voxel (i, j, k) lies at
//   p = origin + D diag(spacing) (i, j, k)^T
// where the columns of D are the unit directions of the index axes in LPS millimetres. This
// file is the one place that converts between index and physical space.
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace lapnav::core {

enum class VoxelType { uint8, int8, uint16, int16, uint32, int32, float32 };

std::string_view voxel_type_name(VoxelType type);
std::size_t voxel_bytes(VoxelType type);
bool is_integer(VoxelType type);

template <class T>
constexpr VoxelType voxel_type_of() {
  if constexpr (std::is_same_v<T, std::uint8_t>)
    return VoxelType::uint8;
  else if constexpr (std::is_same_v<T, std::int8_t>)
    return VoxelType::int8;
  else if constexpr (std::is_same_v<T, std::uint16_t>)
    return VoxelType::uint16;
  else if constexpr (std::is_same_v<T, std::int16_t>)
    return VoxelType::int16;
  else if constexpr (std::is_same_v<T, std::uint32_t>)
    return VoxelType::uint32;
  else if constexpr (std::is_same_v<T, std::int32_t>)
    return VoxelType::int32;
  else if constexpr (std::is_same_v<T, float>)
    return VoxelType::float32;
  else
    static_assert(sizeof(T) == 0, "no voxel type for this C++ type");
}

struct VolumeGeometry {
  std::array<std::size_t, 3> size{};                        // voxels along i, j, k
  Eigen::Vector3d spacing_mm = Eigen::Vector3d::Ones();     // between voxel centres along i, j, k
  Eigen::Vector3d origin_mm = Eigen::Vector3d::Zero();      // centre of voxel (0, 0, 0), LPS
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();  // columns: the index axes in LPS

  std::size_t voxel_count() const { return size[0] * size[1] * size[2]; }
  std::size_t linear(std::size_t i, std::size_t j, std::size_t k) const { return i + size[0] * (j + size[1] * k); }
  double voxel_volume_ml() const { return spacing_mm.prod() / 1000.0; }
  Eigen::Matrix4d index_to_physical() const;
  Eigen::Vector3d physical(const Eigen::Vector3d& index) const;
  Eigen::Vector3d index(const Eigen::Vector3d& physical_mm) const;
  // Within the volume's extent: every index coordinate in [-0.5, size - 0.5].
  bool contains(const Eigen::Vector3d& physical_mm) const;
  // Why this geometry cannot be used (empty, more than max_voxels, spacing not positive and
  // finite, direction not orthonormal within 1e-4: sheared volumes are not supported), or
  // nothing. Readers ask before allocating, so a corrupt header cannot claim the memory.
  static constexpr std::size_t max_voxels = std::size_t{1} << 30;  // 2 GiB of 16-bit voxels
  std::optional<std::string> invalid() const;
};

struct Volume {
  VolumeGeometry geometry;
  VoxelType type = VoxelType::int16;
  std::string units;            // "HU" for CT in Hounsfield units; else what the file says, or empty
  std::vector<std::byte> data;  // i fastest, then j, then k; native byte order

  static Volume zeros(const VolumeGeometry& geometry, VoxelType type);

  template <class T>
  std::span<const T> voxels() const {
    return {reinterpret_cast<const T*>(checked(voxel_type_of<T>())), geometry.voxel_count()};
  }
  template <class T>
  std::span<T> voxels() {
    return {reinterpret_cast<T*>(const_cast<std::byte*>(checked(voxel_type_of<T>()))), geometry.voxel_count()};
  }
  double value(std::size_t linear) const;
  std::pair<double, double> range() const;  // minimum and maximum; (0, 0) when empty

 private:
  const std::byte* checked(VoxelType asked) const;  // the data; a type mismatch is a programming error (LAPNAV_CHECK)
};

}  // namespace lapnav::core
