// MetaImage (.mhd beside its data file, or .mha with the data after the header) through
// MetaIO, ITK's own library for it. Geometry as ITK reads it: Offset is the first voxel's
// centre and the TransformMatrix's n-th row of three is index axis n's direction, both LPS;
// AnatomicalOrientation is informative only and not used (ITK does the same).
#include <metaImage.h>

#include <cstring>
#include <filesystem>

#include "volume_formats.hpp"

namespace lapnav::io::detail {
namespace {

std::optional<core::VoxelType> voxel_type(MET_ValueEnumType t) {
  switch (t) {
    case MET_UCHAR: return core::VoxelType::uint8;
    case MET_CHAR: return core::VoxelType::int8;
    case MET_USHORT: return core::VoxelType::uint16;
    case MET_SHORT: return core::VoxelType::int16;
    case MET_UINT: return core::VoxelType::uint32;
    case MET_INT: return core::VoxelType::int32;
    case MET_FLOAT: return core::VoxelType::float32;
    default: return std::nullopt;
  }
}

MET_ValueEnumType element_type(core::VoxelType t) {
  switch (t) {
    case core::VoxelType::uint8: return MET_UCHAR;
    case core::VoxelType::int8: return MET_CHAR;
    case core::VoxelType::uint16: return MET_USHORT;
    case core::VoxelType::int16: return MET_SHORT;
    case core::VoxelType::uint32: return MET_UINT;
    case core::VoxelType::int32: return MET_INT;
    case core::VoxelType::float32: return MET_FLOAT;
  }
  return MET_NONE;
}

// MetaIO 5.2 returns normally when the voxel data stops short of what the header gives,
// leaving the rest of the buffer as it was. A short read leaves the last byte untouched, so
// it is preset to a marker; where the file's own last byte happens to equal it, a second read
// with another marker decides.
bool read_whole(MetaImage& image, const std::string& path, std::vector<std::byte>& data) {
  for (const std::byte marker : {std::byte{0xa5}, std::byte{0x5a}}) {
    data.back() = marker;
    if (!image.Read(path.c_str(), true, data.data())) return false;
    if (data.back() != marker) return true;
  }
  return false;
}

}  // namespace

core::Result<VolumeFile> read_metaimage(const std::string& path) {
  MetaImage image;
  if (!image.Read(path.c_str(), false))
    return core::invalid(path, "is not a readable MetaImage header");  // the header alone first
  VolumeFile out;
  out.format = "MetaImage";
  const int dims = image.NDims();
  if (dims < 2 || dims > 4 || (dims == 4 && image.DimSize(3) != 1))
    return core::invalid(path, "has " + std::to_string(dims) + " axes; a volume has 3");
  if (image.ElementNumberOfChannels() != 1)
    return core::invalid(
        path, "has " + std::to_string(image.ElementNumberOfChannels()) + " values per voxel; a volume has one");
  const std::optional<core::VoxelType> type = voxel_type(image.ElementType());
  if (!type)
    return core::invalid(
        path, "holds voxels of a type lapnav does not read (only 8-, 16- and 32-bit integers and 32-bit floats)");
  core::VolumeGeometry g;
  g.size = {1, 1, 1};
  const int axes = std::min(dims, 3);
  for (int a = 0; a < axes; ++a) {
    g.size[a] = static_cast<std::size_t>(std::max(image.DimSize(a), 0));
    g.spacing_mm[a] = image.ElementSpacing(a);
    g.origin_mm[a] = image.Position(a);
    for (int r = 0; r < axes; ++r) g.direction(r, a) = image.TransformMatrix(a, r);
  }
  if (dims == 2) out.warnings.push_back("it is 2D: read as one slice 1 mm thick");
  if (const auto why = g.invalid()) return core::invalid(path, *why);
  out.volume = core::Volume::zeros(g, *type);
  if (!read_whole(image, path, out.volume.data)) return core::invalid(path, std::string("MetaImage: ") + truncated);
  return out;
}

core::Status write_metaimage(const std::string& path, const core::Volume& volume) {
  const core::VolumeGeometry& g = volume.geometry;
  const int dims[3] = {static_cast<int>(g.size[0]), static_cast<int>(g.size[1]), static_cast<int>(g.size[2])};
  const double spacing[3] = {g.spacing_mm[0], g.spacing_mm[1], g.spacing_mm[2]};
  MetaImage image(3, dims, spacing, element_type(volume.type), 1, const_cast<std::byte*>(volume.data.data()));
  image.AutoFreeElementData(false);
  for (int a = 0; a < 3; ++a) {
    image.Position(a, g.origin_mm[a]);
    for (int r = 0; r < 3; ++r) image.TransformMatrix(a, r, g.direction(r, a));
  }
  image.CompressedData(false);
  // .mhd: the voxels beside it as NAME.raw; .mha: after the header (LOCAL).
  const std::string data = path.ends_with(".mhd") ? std::filesystem::path(path).stem().string() + ".raw" : "LOCAL";
  if (!image.Write(path.c_str(), data.c_str())) return core::invalid(path, "cannot be written as MetaImage");
  return {};
}

}  // namespace lapnav::io::detail
